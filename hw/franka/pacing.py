"""The bridges' period. A pacer says how long (wall time) until the next tick is due (`remaining`), so that
the bridge's loop can apply set points that arrive meanwhile at once, and `advance`s when the tick
starts. A tick a period or more late starts the schedule again from itself (no burst of ticks to catch up).

- `Periodic`: the wall clock (the sim twin, whose plant steps one period per tick).
- `RobotPaced`: the robot's clock (a real arm): a tick every period of robot time, which on a robot is
  the wall clock, and on an FCI emulator slower than real time is the emulator's (so the runtime's
  trajectories, one period per tick, stay on the robot's time); never longer than `max_wait_s` of wall
  time between two ticks (a robot whose clock stopped still gets its state published)."""
from __future__ import annotations

import time
from collections.abc import Callable

_MIN_WAIT_S = 2e-4  # the least a robot-paced wait sleeps before asking the robot's clock again


class Periodic:
    def __init__(self, period_s: float) -> None:
        self.period_s = period_s
        self._deadline = time.perf_counter()

    def remaining(self) -> float:
        return self._deadline - time.perf_counter()

    def advance(self) -> None:
        now = time.perf_counter()
        self._deadline += self.period_s
        if self._deadline <= now:  # a period or more late: the schedule starts again from this tick
            self._deadline = now + self.period_s

    def __call__(self) -> None:
        """Sleep to the next tick's start (for loops that do nothing between ticks)."""
        left = self.remaining()
        if left > 0:
            time.sleep(left)
        self.advance()


class RobotPaced:
    def __init__(self, period_s: float, robot_time: Callable[[], float], max_wait_s: float | None = None) -> None:
        self.period_s = period_s
        self._robot_time = robot_time
        self._max_wait_s = 10 * period_s if max_wait_s is None else max_wait_s
        now = self._now()
        self._next = -float("inf") if now is None else now
        self._wall_deadline = time.perf_counter()

    def _now(self) -> float | None:
        """The robot's clock; None when the robot cannot be asked (the tick is due: its read says why)."""
        try:
            return float(self._robot_time())
        except Exception:  # noqa: BLE001 - the tick's read raises the driver's fault
            return None

    def remaining(self) -> float:
        wall_left = self._wall_deadline - time.perf_counter()
        now = self._now()
        if now is None:
            return 0.0
        robot_left = self._next - now
        if robot_left <= 0 or wall_left <= 0:
            return 0.0
        # the robot's clock runs at most as fast as the wall clock: sleeping what is left of the period is
        # never too long; an emulator slower than real time is asked again after that
        return min(max(robot_left, _MIN_WAIT_S), wall_left)

    def advance(self) -> None:
        now = self._now()
        if now is not None:
            self._next += self.period_s
            if self._next <= now:  # a period or more late (or the first tick): start again from here
                self._next = now + self.period_s
        self._wall_deadline = time.perf_counter() + self._max_wait_s
