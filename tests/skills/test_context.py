"""A skill's view of the context: the ground truth only for an implementation that declares it uses it
(and a config error where the backend has none); everything else shared, the task's state included."""
from __future__ import annotations

from pathlib import Path

import pytest

from runtime.config import ConfigError, load_config
from skills.align import HeuristicAlign, LearnedAlign, OracleAlign, ServiceAlign
from skills.assemble import HeuristicAssemble, LearnedAssemble, OracleAssemble, ServiceAssemble
from skills.cap_close import HeuristicCapClose, OracleCapClose
from skills.move import MoveSkill
from skills.pick import HeuristicPick, LearnedPick, OraclePick, ServicePick
from tests.skills.fake_robot import FakeController, fake_context

ROOT = Path(__file__).resolve().parents[2]
FRANKA = ["backend.kind=franka", "backend.franka={hosts: {left: 172.16.0.2, right: 172.16.0.3}}"]


def test_only_the_oracles_declare_they_use_the_truth():
    assert all(cls.uses_truth for cls in (OraclePick, OracleAlign, OracleAssemble, OracleCapClose))
    assert not any(cls.uses_truth for cls in (HeuristicPick, ServicePick, LearnedPick, HeuristicAlign, ServiceAlign,
                                              LearnedAlign, HeuristicAssemble, ServiceAssemble, LearnedAssemble,
                                              HeuristicCapClose, MoveSkill))


def test_a_skill_gets_the_truth_only_if_it_declares_it():
    truth = object()
    ctx = fake_context(FakeController(), truth=truth)
    assert ctx.for_skill(OraclePick, 0).truth is truth
    assert ctx.for_skill(HeuristicPick, 0).truth is None


def test_the_views_share_the_task_state_and_the_random_generator():
    ctx = fake_context(FakeController())
    first, retry = ctx.for_skill(HeuristicPick, 0), ctx.for_skill(HeuristicPick, 2)
    assert (first.attempt, retry.attempt) == (0, 2)
    assert first.task is ctx.task and retry.task is ctx.task and retry.rng is ctx.rng
    first.task.parts["left"] = "piece_0"
    assert retry.task.parts == {"left": "piece_0"}


def test_an_oracle_on_a_backend_without_truth_is_a_config_error_naming_the_state():
    with pytest.raises(ConfigError) as err:
        load_config(ROOT / "robot.yaml", [*FRANKA, "task.states.pick.impl=oracle"])
    issue = err.value.issues[0]
    assert issue.path == "task.states.pick.impl"
    assert "'oracle' uses the simulator's ground truth, which backend 'franka' does not have" in issue.message


def test_the_camera_based_implementations_load_on_a_backend_without_truth():
    cfg = load_config(ROOT / "robot.yaml", FRANKA)
    assert {st.impl for st in cfg.task.states.values()} == {"heuristic"}
