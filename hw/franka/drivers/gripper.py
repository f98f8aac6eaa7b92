"""A real gripper beside the set-point stream: its blocking moves and grasps run on a thread of their
own, the newest request replacing any that waits, and the width is polled while it is idle."""
from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable

POLL_S = 0.02


class GripperWorker:
    def __init__(self, move: Callable[[float, float], object], grasp: Callable[[float, float, float], object],
                 width: Callable[[], float]) -> None:
        self._move, self._grasp, self._read_width = move, grasp, width
        self.width = float(width())
        self.speed = 0.0
        self._pending: tuple[float, float, float] | None = None
        self._wake = threading.Condition()
        self._closed = False
        self._thread = threading.Thread(target=self._run, name="gripper", daemon=True)
        self._thread.start()

    def request(self, width: float, speed: float, max_force: float) -> None:
        with self._wake:
            self._pending = (width, speed, max_force)
            self._wake.notify()

    def _run(self) -> None:
        while True:
            with self._wake:
                self._wake.wait_for(lambda: self._pending is not None or self._closed, timeout=POLL_S)
                if self._closed:
                    return
                job, self._pending = self._pending, None
            try:
                if job is not None:
                    width, speed, force = job
                    # Opening is a move; closing is a grasp that succeeds wherever the fingers stop.
                    (self._move(width, speed) if width >= self.width else self._grasp(width, speed, force))
                self._update_width()
            except Exception as error:  # noqa: BLE001 - a failed grasp is logged, the stream goes on
                print(f"gripper: {type(error).__name__}: {error}", file=sys.stderr, flush=True)

    def _update_width(self) -> None:
        t0, w0 = time.monotonic(), self.width
        self.width = float(self._read_width())
        self.speed = (self.width - w0) / max(time.monotonic() - t0, POLL_S)

    def close(self) -> None:
        with self._wake:
            self._closed = True
            self._wake.notify()
        self._thread.join(timeout=2.0)
