"""ruckig-backed joint trajectories stay within the datasheet limits and respect the joint range."""
from __future__ import annotations

import numpy as np
import pytest

from hw.config import LimitsConfig
from hw.panda import limits as panda
from runtime.trajectory import JointTrajectory, TrajectoryError

DT = 0.002


def run(traj: JointTrajectory, max_steps: int = 5000) -> np.ndarray:
    qs = [traj.q.copy()]
    for _ in range(max_steps):
        traj.step()
        qs.append(traj.q.copy())
        if traj.finished:
            break
    return np.array(qs)


def derivatives(qs: np.ndarray):
    v = np.diff(qs, axis=0) / DT
    a = np.diff(v, axis=0) / DT
    j = np.diff(a, axis=0) / DT
    return v, a, j


def test_reaches_target_within_limits():
    traj = JointTrajectory(DT, LimitsConfig(), panda.Q_READY)
    target = panda.Q_READY + np.array([0.8, -0.5, 0.6, 0.7, -1.0, 0.9, 1.2])
    assert traj.move_to(target)
    qs = run(traj)
    assert traj.finished and np.allclose(qs[-1], target, atol=1e-9)
    v, a, j = derivatives(qs)
    assert np.all(np.abs(v) <= panda.DQ_MAX * (1 + 1e-6))
    assert np.all(np.abs(a) <= panda.DDQ_MAX * (1 + 1e-3))
    # Finite differences of a jerk-limited profile sampled at dt stay within the jerk bound.
    assert np.all(np.abs(j) <= panda.DDDQ_MAX * 1.01)


def test_speed_scaling_and_lowered_limits():
    slow = LimitsConfig(velocity=[0.5] * 7)
    traj = JointTrajectory(DT, slow, panda.Q_READY)
    traj.move_to(panda.Q_READY + 1.0, speed=0.5)
    v, _, _ = derivatives(run(traj))
    assert np.abs(v).max() <= 0.25 + 1e-6


def test_a_gentle_move_keeps_to_its_fraction_of_the_acceleration_and_jerk_limits():
    traj = JointTrajectory(DT, LimitsConfig(), panda.Q_READY)
    target = panda.Q_READY + np.array([0.5, -0.3, 0.4, 0.5, -0.6, 0.5, 0.8])
    traj.move_to(target, speed=0.3)
    _, a_default, _ = derivatives(run(traj))
    traj.move_to(panda.Q_READY, speed=0.3, accel=0.1)
    _, a, j = derivatives(run(traj))
    assert np.all(np.abs(a) <= 0.1 * panda.DDQ_MAX * (1 + 1e-3))
    assert np.all(np.abs(j) <= 0.1 * panda.DDDQ_MAX * 1.01)
    assert np.abs(a_default).max() > 2 * np.abs(a).max()  # the default at speed 0.3: sqrt(0.3) of the limit
    with pytest.raises(ValueError, match="accel"):
        traj.move_to(target, accel=0.0)


def test_targets_outside_range_are_clamped():
    traj = JointTrajectory(DT, LimitsConfig(), panda.Q_READY)
    target = panda.Q_READY.copy()
    target[3] = 0.5  # q4 must stay below -0.0698
    assert traj.move_to(target) is False
    qs = run(traj)
    assert qs[:, 3].max() <= panda.Q_MAX[3] - LimitsConfig().position_margin_rad + 1e-12


def test_hold_stops_smoothly_from_full_speed():
    traj = JointTrajectory(DT, LimitsConfig(), panda.Q_READY)
    traj.move_to(panda.Q_READY + 1.5)
    for _ in range(150):
        traj.step()
    assert np.abs(traj.dq).max() > 1.0
    traj.hold()
    qs = run(traj)
    v, a, _ = derivatives(qs)
    assert np.abs(traj.dq).max() < 1e-9
    assert np.all(np.abs(a) <= panda.DDQ_MAX * (1 + 1e-3))


def test_rejects_bad_targets():
    traj = JointTrajectory(DT, LimitsConfig(), panda.Q_READY)
    with pytest.raises(TrajectoryError):
        traj.move_to(np.full(7, np.nan))
    with pytest.raises(ValueError):
        traj.move_to(panda.Q_READY, speed=0.0)
