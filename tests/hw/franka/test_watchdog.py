"""The bridge's watchdog with a fake arm and an injected robot clock: which set point the arm tracks,
when it holds, what it drops and what faults it latches."""
from __future__ import annotations

import numpy as np
import pytest

from hw.franka.messages import Setpoint
from hw.franka.watchdog import MAX_DETAIL_CHARS, Guards, Watchdog
from hw.panda import limits as panda

Q0 = panda.Q_READY.copy()
TIMEOUT = 0.05


class FakeArm:
    """A measured position and a robot clock the test moves by hand."""

    def __init__(self) -> None:
        self.time = 10.0
        self.q = Q0.copy()

    def tick(self, dt: float = 0.002) -> None:
        self.time += dt


@pytest.fixture
def arm() -> FakeArm:
    return FakeArm()


@pytest.fixture
def wd() -> Watchdog:
    w = Watchdog(Guards(panda.Q_MIN.copy(), panda.Q_MAX.copy(), panda.DQ_MAX.copy(), 0.1, TIMEOUT))
    w.runtime_alive = True
    return w


def sp(seq: int, stamp: float, q: np.ndarray | None = None, dq: np.ndarray | None = None,
       session: str = "a", ttl: float = TIMEOUT) -> Setpoint:
    return Setpoint(session, seq, Q0 + 0.01 if q is None else q, np.zeros(7) if dq is None else dq, stamp, ttl)


def test_it_holds_the_measured_position_until_a_set_point_comes(wd, arm):
    target = wd.target(arm.time, arm.q)
    assert target.holding and np.array_equal(target.q, Q0) and not target.dq.any()
    assert wd.offer(sp(0, arm.time), arm.time, arm.q) is None
    target = wd.target(arm.time, arm.q)
    assert not target.holding and np.allclose(target.q, Q0 + 0.01) and wd.applied_seq == 0


def test_a_stream_past_its_timeout_holds_where_the_arm_was_then_and_resumes(wd, arm):
    wd.offer(sp(0, arm.time), arm.time, arm.q)
    arm.tick(TIMEOUT - 0.002)
    assert not wd.target(arm.time, arm.q).holding
    arm.tick(0.004)
    arm.q = Q0 + 0.005
    held = wd.target(arm.time, arm.q)
    assert held.holding and np.allclose(held.q, Q0 + 0.005)
    arm.q = Q0 + 0.007  # the arm settles; the hold stays where it began
    assert np.allclose(wd.target(arm.time, arm.q).q, Q0 + 0.005)
    assert wd.offer(sp(1, arm.time), arm.time, arm.q) is None
    assert not wd.target(arm.time, arm.q).holding


def test_late_out_of_order_and_future_set_points_are_dropped(wd, arm):
    assert wd.offer(sp(5, arm.time), arm.time, arm.q) is None
    assert wd.offer(sp(5, arm.time), arm.time, arm.q) == "out_of_order"
    assert wd.offer(sp(3, arm.time), arm.time, arm.q) == "out_of_order"
    assert wd.offer(sp(6, arm.time - 0.2), arm.time, arm.q) == "late"
    assert wd.offer(sp(7, arm.time + 1.0), arm.time, arm.q) == "late"
    assert wd.offer(sp(8, arm.time - 0.03, ttl=0.02), arm.time, arm.q) == "late"  # its own, shorter TTL
    assert wd.applied_seq == 5 and dict(wd.dropped) == {"out_of_order": 2, "late": 3}
    assert not wd.faults


@pytest.mark.parametrize("name, q, dq", [
    ("position_limit", Q0 + np.r_[0, 0, 0, 3.0, 0, 0, 0], None),
    ("velocity_limit", None, np.r_[0, 0, 0, 0, 0, 0, 3.0]),
    ("jump", Q0 + np.r_[0.2, 0, 0, 0, 0, 0, 0], None),
])
def test_a_guard_refuses_the_set_point_latches_a_fault_and_holds(wd, arm, name, q, dq):
    wd.offer(sp(0, arm.time), arm.time, arm.q)
    arm.q = Q0 + 0.002
    assert wd.offer(sp(1, arm.time, q, dq), arm.time, arm.q) == name
    assert wd.faults == (name,) and "set point 1" in wd.fault_detail
    held = wd.target(arm.time, arm.q)
    assert held.holding and np.allclose(held.q, Q0 + 0.002)
    assert wd.offer(sp(2, arm.time), arm.time, arm.q) == "faulted"  # nothing moves it until recovery
    arm.tick(1.0)
    assert wd.faults == (name,)  # never cleared by time


def test_a_reflex_latches_until_an_explicit_recovery(wd, arm):
    wd.offer(sp(0, arm.time), arm.time, arm.q)
    wd.fault(("communication_constraints_violation",), "reflex", arm.q)
    assert wd.target(arm.time, arm.q).holding and wd.applied_seq == -1
    arm.q = Q0 + 0.003
    wd.recover(arm.q)
    assert not wd.faults and wd.target(arm.time, arm.q).holding
    assert np.allclose(wd.target(arm.time, arm.q).q, Q0 + 0.003)
    assert wd.offer(sp(1, arm.time), arm.time, arm.q) is None  # the same runtime streams on
    assert not wd.target(arm.time, arm.q).holding


def test_a_fault_raised_at_every_tick_is_described_once_and_bounded(wd, arm):
    for _ in range(500):  # a driver raises its reflex again at every tick until recovery
        wd.fault(("control_exception",), "libfranka: motion aborted by reflex! " + "x" * 100, arm.q)
    assert wd.faults == ("control_exception",)
    assert wd.fault_detail == "libfranka: motion aborted by reflex! " + "x" * 100
    wd.fault(("joint_limit",), "y" * 10 * MAX_DETAIL_CHARS, arm.q)
    assert wd.faults == ("control_exception", "joint_limit") and len(wd.fault_detail) == MAX_DETAIL_CHARS


def test_without_the_runtimes_liveliness_the_arm_holds(wd, arm):
    wd.offer(sp(0, arm.time), arm.time, arm.q)
    wd.runtime_alive = False
    assert wd.target(arm.time, arm.q).holding


def test_another_runtime_takes_over_only_while_the_arm_holds(wd, arm):
    wd.offer(sp(7, arm.time, session="a"), arm.time, arm.q)
    assert wd.offer(sp(0, arm.time, session="b"), arm.time, arm.q) == "busy"
    arm.tick(2 * TIMEOUT)
    assert wd.offer(sp(0, arm.time, session="b"), arm.time, arm.q) is None  # its seq counts from 0 again
    assert wd.applied_seq == 0


def test_a_stream_resuming_after_a_hold_is_checked_against_where_it_stopped(wd, arm):
    wd.offer(sp(0, arm.time, Q0 + 0.08), arm.time, arm.q)  # the arm lags its set point by 0.08 rad
    arm.tick(2 * TIMEOUT)
    assert wd.target(arm.time, arm.q).holding
    assert wd.offer(sp(1, arm.time, Q0 + 0.085), arm.time, arm.q) is None  # 0.085 from measured, continuous
    assert wd.offer(sp(2, arm.time, Q0 + 0.2), arm.time, arm.q) == "jump"
