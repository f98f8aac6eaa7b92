"""Real-time scheduling (hw/realtime_priority.py): a thread runs SCHED_FIFO inside the block and as before
after it, a thread it starts drops back to time sharing, and a refusal by the OS is a warning."""
from __future__ import annotations

import os
import threading

import pytest

from hw.realtime_priority import fifo_allowed, fifo_priority, normal_priority

pytestmark = pytest.mark.skipif(not hasattr(os, "sched_setscheduler"), reason="no scheduling policies on this OS")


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
