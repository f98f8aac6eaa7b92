"""Calls handed to a loop's thread: run there, in order, when the loop serves them; a call's error goes to
its asker, one the queue does not pass on stays on the loop's thread."""
from __future__ import annotations

import threading

import pytest

from hw.loop_calls import LoopCalls


def test_calls_run_on_the_serving_thread_in_order_and_answer_their_askers():
    calls: LoopCalls[tuple[int, int]] = LoopCalls()
    ran: list[int] = []
    futures = [calls.submit(lambda k=k: (ran.append(k), threading.get_ident())[1]) for k in range(3)]
    asker = threading.Thread(target=lambda: futures.append(calls.submit(lambda: threading.get_ident())))
    asker.start()
    asker.join()
    assert not any(f.done() for f in futures)  # nothing runs until the loop serves
    calls.serve()
    assert ran == [0, 1, 2]
    assert {f.result(timeout=0) for f in futures} == {threading.get_ident()}


def test_an_error_goes_to_the_asker_and_the_loop_goes_on():
    calls: LoopCalls[int] = LoopCalls()
    failing = calls.submit(lambda: 1 // 0)
    fine = calls.submit(lambda: 7)
    calls.serve()
    with pytest.raises(ZeroDivisionError):
        failing.result(timeout=0)
    assert fine.result(timeout=0) == 7


def _interrupted() -> int:
    raise KeyboardInterrupt


def test_errors_beyond_what_the_queue_passes_stay_on_the_loop_thread():
    calls: LoopCalls[int] = LoopCalls()
    asked = calls.submit(_interrupted)
    with pytest.raises(KeyboardInterrupt):
        calls.serve()
    assert not asked.done()
    everything: LoopCalls[int] = LoopCalls(passes=BaseException)  # the controller's: the skill's thread gets all
    asked = everything.submit(_interrupted)
    everything.serve()
    with pytest.raises(KeyboardInterrupt):
        asked.result(timeout=0)
