"""The bridges' pacers: a real arm's bridge ticks every period of the robot's clock (however fast that clock
runs against the wall), and still ticks when the robot's clock stops; the twin's ticks on the wall clock."""
from __future__ import annotations

import time

from hw.franka.pacing import Periodic, RobotPaced

PERIOD = 0.002


def _ticks(pacer, seconds: float) -> list[float]:
    """Run a bridge-like loop for `seconds` of wall time; the wall times at which ticks started."""
    starts, end = [], time.perf_counter() + seconds
    while time.perf_counter() < end:
        pacer.advance()
        starts.append(time.perf_counter())
        while (left := pacer.remaining()) > 0:
            time.sleep(left)
    return starts


def test_a_robot_paced_bridge_ticks_once_per_period_of_robot_time():
    t0 = time.perf_counter()
    slow = lambda: 0.25 * (time.perf_counter() - t0)  # noqa: E731 - an emulator at a quarter of real time
    robot_times = []
    pacer = RobotPaced(PERIOD, slow)
    end = time.perf_counter() + 0.4
    while time.perf_counter() < end:
        pacer.advance()
        robot_times.append(slow())
        while (left := pacer.remaining()) > 0:
            time.sleep(left)
    # tick k starts once the robot's clock reached k periods after the first (never early), and there are
    # about as many ticks as periods of robot time (a loaded machine may start some late, not skip them)
    # (the first tick's robot time is read just after the pacer read it: half a period of slack for that)
    assert all(t >= robot_times[0] + k * PERIOD - PERIOD / 2 for k, t in enumerate(robot_times))
    periods = (robot_times[-1] - robot_times[0]) / PERIOD
    assert 0.5 * periods <= len(robot_times) - 1 <= periods + 1


def test_a_stopped_robot_clock_still_ticks_every_max_wait():
    starts = _ticks(RobotPaced(PERIOD, lambda: 1.0, max_wait_s=0.02), 0.2)
    assert 5 <= len(starts) <= 11
    assert min(b - a for a, b in zip(starts, starts[1:])) >= 0.019


def test_a_robot_that_cannot_be_asked_makes_the_tick_due():
    def broken() -> float:
        raise RuntimeError("connection lost")

    pacer = RobotPaced(PERIOD, broken)
    pacer.advance()
    assert pacer.remaining() == 0.0  # the tick's read then reports why


def test_the_wall_clock_pacer_keeps_the_period_and_restarts_it_after_an_overrun():
    pacer = Periodic(PERIOD)
    starts = _ticks(pacer, 0.1)
    assert 40 <= len(starts) <= 51
    time.sleep(0.02)  # a tick 10 periods late: the next is a period after it, not a burst of catch-up ticks
    pacer.advance()
    assert pacer.remaining() > 0.5 * PERIOD
