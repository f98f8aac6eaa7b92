"""Real-time scheduling (runtime/realtime_priority.py): the realtime loop's thread runs SCHED_FIFO while a
skill's worker thread runs time-shared; a refusal by the OS is a warning, never a failed run."""
from __future__ import annotations

import os
import threading

import pytest

from runtime.config import load_config
from runtime.episode import run_episode
from runtime.realtime_priority import fifo_priority, normal_priority
from skills.base import Result, Run
from tests.fixtures.compute_skill import Compute, compute_config

pytestmark = pytest.mark.skipif(not hasattr(os, "sched_setscheduler"), reason="no scheduling policies on this OS")


def fifo_allowed() -> bool:
    with fifo_priority(1, lambda _: None) as allowed:
        return allowed


needs_fifo = pytest.mark.skipif(not fifo_allowed(), reason="this user may not use SCHED_FIFO (no rtprio limit)")


@needs_fifo
def test_the_thread_runs_fifo_inside_and_time_shared_after():
    assert os.sched_getscheduler(0) == os.SCHED_OTHER
    with fifo_priority(12, pytest.fail) as fifo:
        assert fifo
        assert os.sched_getscheduler(0) == os.SCHED_FIFO
        assert os.sched_getparam(0).sched_priority == 12
    assert os.sched_getscheduler(0) == os.SCHED_OTHER


def test_a_refusal_warns_and_leaves_the_policy(monkeypatch):
    def refuse(*_):
        raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr(os, "sched_setscheduler", refuse)
    warnings: list[str] = []
    with fifo_priority(40, warnings.append) as fifo:
        assert not fifo
        assert os.sched_getscheduler(0) == os.SCHED_OTHER
    assert len(warnings) == 1
    assert "controller.realtime_priority 40" in warnings[0] and "rtprio" in warnings[0]


def test_none_changes_nothing():
    with fifo_priority(None, pytest.fail) as fifo:
        assert not fifo


@needs_fifo
def test_a_thread_started_from_a_fifo_thread_drops_back_to_time_sharing():
    seen = {}

    def worker():
        seen["inherited"] = os.sched_getscheduler(0)
        normal_priority()
        seen["after"] = os.sched_getscheduler(0)

    with fifo_priority(5, pytest.fail):
        thread = threading.Thread(target=worker)
        thread.start()
        thread.join()
    assert seen == {"inherited": os.SCHED_FIFO, "after": os.SCHED_OTHER}


class PolicyProbe(Compute):
    """Instead of computing, notes the scheduling policy of its own thread and of the loop's (the main)."""

    impl = "policy_probe"
    seen: dict[str, int] = {}

    def run(self) -> Run:
        yield
        PolicyProbe.seen = {"skill": os.sched_getscheduler(0),
                            "loop": os.sched_getscheduler(threading.main_thread().native_id)}
        yield
        return Result.ok("noted")


@needs_fifo
@pytest.mark.slow
@pytest.mark.parametrize("clock, loop_policy", [("realtime", "SCHED_FIFO"), ("lockstep", "SCHED_OTHER")])
def test_only_the_realtime_loop_runs_fifo_and_never_the_skill(tmp_path, clock, loop_policy):
    config = compute_config(tmp_path, seconds=0.0, clock=clock)
    cfg = load_config(config, ["recording.enabled=false", f"task.states.compute.impl={__name__}:PolicyProbe"])
    assert threading.current_thread() is threading.main_thread()
    verdict = run_episode(cfg, tmp_path / "runs").verdict
    assert verdict.status == "succeeded", verdict.reason
    assert PolicyProbe.seen == {"skill": os.SCHED_OTHER, "loop": getattr(os, loop_policy)}
    assert os.sched_getscheduler(0) == os.SCHED_OTHER, "the policy is restored after the run"
