"""SkillWorker: a skill's steps run on their own thread, can be waited for with a timeout, name what
they compute, and end when cancelled, also in the middle of a computation."""
from __future__ import annotations

import threading
import time

from runtime.skill_worker import SkillWorker
from skills.base import Result


def spin_forever():
    while True:
        sum(i for i in range(1000))


def test_steps_run_on_the_worker_thread_and_return_the_result():
    seen = []

    def body():
        seen.append(threading.get_ident())
        yield
        seen.append(threading.get_ident())
        return Result.ok("two steps")

    w = SkillWorker(body(), "two")
    for _ in range(2):
        w.resume()
        assert w.wait(1.0)
    assert w.finished and w.result == Result.ok("two steps")
    assert seen[0] == seen[1] != threading.get_ident()


def test_a_long_step_does_not_block_the_caller_and_names_what_it_computes():
    def body():
        spin_forever()
        yield

    w = SkillWorker(body(), "spin")
    w.resume()
    try:
        t0 = time.perf_counter()
        assert not w.wait(0.05)
        assert time.perf_counter() - t0 < 0.5
        assert w.busy and w.computing_for_s() > 0.0
        assert "test_skill_worker.py:spin_forever" in w.activity()
    finally:
        w.cancel()
    deadline = time.perf_counter() + 1.0
    while w._thread.is_alive() and time.perf_counter() < deadline:
        time.sleep(0.01)
    assert not w._thread.is_alive(), "a cancelled computation must end"
    assert w.finished and w.result is None


def test_cancel_at_a_yield_closes_the_generator_on_its_own_thread():
    closed_on = []

    def body():
        try:
            while True:
                yield
        finally:
            closed_on.append(threading.get_ident())

    w = SkillWorker(body(), "idle")
    w.resume()
    assert w.wait(1.0)
    worker_thread = w.thread_id
    w.cancel()
    w._thread.join(1.0)
    assert closed_on == [worker_thread]


def test_an_exception_in_the_skill_is_handed_to_the_caller():
    def body():
        yield
        raise ValueError("bad plan")

    w = SkillWorker(body(), "raises")
    w.resume()
    w.wait(1.0)
    w.resume()
    w.wait(1.0)
    assert w.finished and isinstance(w.error, ValueError)
