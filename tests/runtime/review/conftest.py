"""Real short runs to review, each made once per session (in-process, on the Drake sim): a motion-only run
that succeeds, one interrupted in its second state, a pick failure and an align failure, both forced by
the config so that they fail the same way whatever the grasps do."""
from __future__ import annotations

from pathlib import Path

import pytest

from runtime.config import load_config
from runtime.episode import run_episode
from runtime.stop import StopFlag

ROOT = Path(__file__).resolve().parents[3]
MOVE_YAML = ROOT / "configs" / "move.yaml"
ROBOT_YAML = ROOT / "robot.yaml"
# A finger-gap check no grasp passes (the fingers cannot stay 80 mm apart on a piece): pick fails whatever
# the grasps; for the align failure its failure leads on to align, which then has no pieces to carry.
NO_GRASP_PASSES = ["seed=0", "task.states.pick.params.min_finger_gap_m=0.08"]
PICK_FAILURE = [*NO_GRASP_PASSES, "task.states.pick.retries=1"]
ALIGN_FAILURE = [*NO_GRASP_PASSES, "task.states.pick.retries=0", "task.states.pick.transitions.failed=align"]


def episode(tmp_path_factory, config: Path, overrides: list[str], stop: StopFlag | None = None,
            progress=None) -> Path:
    out = tmp_path_factory.mktemp("runs")
    return run_episode(load_config(config, overrides), out, stop=stop, progress=progress).run_dir


@pytest.fixture(scope="session")
def move_run(tmp_path_factory) -> Path:
    return episode(tmp_path_factory, MOVE_YAML, [])


@pytest.fixture(scope="session")
def interrupted_run(tmp_path_factory) -> Path:
    """Stopped as a Ctrl-C would stop it, as soon as its first state ends (so: in `reach`)."""
    stop = StopFlag()
    return episode(tmp_path_factory, MOVE_YAML, [], stop=stop, progress=lambda line: stop.request("SIGINT"))


@pytest.fixture(scope="session")
def pick_failure(tmp_path_factory) -> Path:
    return episode(tmp_path_factory, ROBOT_YAML, PICK_FAILURE)


@pytest.fixture(scope="session")
def align_failure(tmp_path_factory) -> Path:
    return episode(tmp_path_factory, ROBOT_YAML, ALIGN_FAILURE)
