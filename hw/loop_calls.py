"""Calls other threads hand to a control loop's thread, run there between ticks: what only that thread may
do (step or render the plant, whose GL context is the thread's own; read the robot it drives) is queued
with a Future, and the asking thread waits on the Future. The runtime's controller, a robot bridge and the
sim twin each keep one."""
from __future__ import annotations

import queue
from concurrent.futures import Future
from typing import Callable, Generic, TypeVar

T = TypeVar("T")


class LoopCalls(Generic[T]):
    def __init__(self, passes: type[BaseException] = Exception) -> None:
        """`passes`: the errors a call raises that go to its asker; others propagate on the loop's thread."""
        self._queue: queue.SimpleQueue[tuple[Callable[[], T], Future]] = queue.SimpleQueue()
        self._passes = passes

    def submit(self, call: Callable[[], T]) -> Future:
        """Queue `call` for the loop's thread (any thread); its result or error comes in the Future."""
        done: Future = Future()
        self._queue.put((call, done))
        return done

    def serve(self) -> None:
        """Run every call queued so far (the loop's thread, once a period)."""
        while True:
            try:
                call, done = self._queue.get_nowait()
            except queue.Empty:
                return
            try:
                done.set_result(call())
            except self._passes as error:  # noqa: BLE001 - the asker gets it
                done.set_exception(error)
