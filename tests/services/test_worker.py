"""runtime/services/worker.py on its own: a real spawned child doing slow work, watched as a service's
main loop watches it (no Zenoh)."""
from __future__ import annotations

import os
import signal
import threading
import time
from collections.abc import Iterator

import pytest

from runtime.services.worker import DEADLINE, LOST_S, Worker, WorkerStartError
from tests.services.slow_work import broken_work, echo_work
from transport.codec import RequestError


class Watched:
    """A Worker and the loop that watches it every 0.05 s, as a service's main loop does."""

    def __init__(self, worker: Worker) -> None:
        self.worker = worker
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)

    def _loop(self) -> None:
        while not self._stop.wait(0.05):
            self.worker.watch()

    def start(self) -> Watched:
        self.worker.wait_ready(threading.Event())
        self._thread.start()
        return self

    def wait_healthy(self, want: bool, timeout: float) -> float:
        """Seconds until the worker says it can answer (`want` True) or cannot (fails after `timeout`)."""
        started = time.monotonic()
        while self.worker.watch() != want:
            assert time.monotonic() - started < timeout, f"the worker did not become healthy={want} in {timeout} s"
            time.sleep(0.01)
        return time.monotonic() - started

    def close(self) -> None:
        self._stop.set()
        self._thread.join()
        self.worker.stop()


@pytest.fixture
def watched() -> Iterator[Watched]:
    running = Watched(Worker("test", echo_work, deadline_s=1.0)).start()
    yield running
    running.close()


def test_replies_refusals_and_crashes_come_back_and_the_worker_goes_on(watched):
    worker = watched.worker
    watched.wait_healthy(True, 2.0)
    assert worker.call(b"0", time.monotonic()) == b"0"
    with pytest.raises(RequestError, match="refused") as info:
        worker.call(b"refuse", time.monotonic())
    assert info.value.field == "x"
    with pytest.raises(RequestError, match="ValueError: boom") as info:
        worker.call(b"crash", time.monotonic())
    assert info.value.field == ""
    assert worker.call(b"0.01", time.monotonic()) == b"0.01"


def test_work_past_its_deadline_is_stopped_and_the_next_request_served(watched):
    worker = watched.worker
    first = worker.pid
    started = time.monotonic()
    with pytest.raises(RequestError, match=r"deadline exceeded \(1 s\)") as info:
        worker.call(b"30", started)
    assert info.value.field == DEADLINE
    assert 1.0 <= time.monotonic() - started < 1.5
    assert worker.pid != first
    watched.wait_healthy(True, 5.0)
    assert worker.call(b"0", time.monotonic()) == b"0"


def test_a_request_waiting_behind_a_stuck_one_gets_the_deadline_reply_too(watched):
    worker = watched.worker
    late: list[RequestError] = []

    def stuck() -> None:
        with pytest.raises(RequestError) as info:
            worker.call(b"30", time.monotonic())
        late.append(info.value)

    thread = threading.Thread(target=stuck)
    thread.start()
    time.sleep(0.3)
    started = time.monotonic()
    with pytest.raises(RequestError, match=r"deadline exceeded \(1 s\) while it waited for earlier requests"):
        worker.call(b"0", started - 0.5)  # its deadline comes before the stuck one's
    assert time.monotonic() - started < 0.7
    thread.join(5)
    assert late and late[0].field == DEADLINE


def test_a_stopped_child_is_down_until_continued(watched):
    worker = watched.worker
    watched.wait_healthy(True, 2.0)
    os.kill(worker.pid, signal.SIGSTOP)
    try:
        assert LOST_S <= watched.wait_healthy(False, 2.0) + 0.1
    finally:
        os.kill(worker.pid, signal.SIGCONT)
    assert watched.wait_healthy(True, 1.0) < 1.0
    assert worker.call(b"0", time.monotonic()) == b"0"


def test_a_child_silent_for_too_long_is_replaced():
    watched = Watched(Worker("test", echo_work, deadline_s=1.0, restart_s=1.5)).start()
    try:
        worker = watched.worker
        first = worker.pid
        watched.wait_healthy(True, 2.0)
        os.kill(first, signal.SIGSTOP)
        watched.wait_healthy(False, 2.0)
        watched.wait_healthy(True, 6.0)
        assert worker.pid != first
        assert worker.call(b"0", time.monotonic()) == b"0"
    finally:
        watched.close()


def test_a_killed_child_is_replaced(watched):
    worker = watched.worker
    first = worker.pid
    os.kill(first, signal.SIGKILL)
    watched.wait_healthy(False, 1.0)
    watched.wait_healthy(True, 5.0)
    assert worker.pid != first
    assert worker.call(b"0", time.monotonic()) == b"0"


def test_stop_answers_a_waiting_request_at_once(watched):
    worker = watched.worker
    errors: list[RequestError] = []

    def waiting() -> None:
        try:
            worker.call(b"30", time.monotonic())
        except RequestError as error:
            errors.append(error)

    thread = threading.Thread(target=waiting)
    thread.start()
    time.sleep(0.3)
    started = time.monotonic()
    worker.stop()
    thread.join(1.0)
    assert not thread.is_alive() and time.monotonic() - started < 0.5
    assert errors[0].problem == "the service is stopping"


def test_a_child_that_cannot_make_its_work_says_why():
    worker = Worker("test", broken_work, deadline_s=1.0)
    try:
        with pytest.raises(WorkerStartError, match="cannot load the model"):
            worker.wait_ready(threading.Event())
    finally:
        worker.stop()
