"""The controller's kinematic model: FK agrees with the sim plant, IK round-trips FK within tolerance and
the joint limits, the Jacobian matches finite differences, and links can be drawn from joints."""
from __future__ import annotations

import numpy as np
import pytest

from hw.panda import limits
from runtime.config.loader import validate_config
from runtime.kinematics import Kinematics


@pytest.fixture(scope="module")
def arms():
    cfg = validate_config(
        {
            "arms": [
                {"name": "left", "base": {"xyz": [0.0, -0.6, 0.0], "rpy_deg": [0, 0, 90]}},
                {"name": "right", "base": {"xyz": [0.0, 0.6, 0.0], "rpy_deg": [0, 0, -90]}},
            ],
            "task": {"initial": "idle", "states": {"idle": {"skill": "move", "params": {"arms": {"left": {"named": "ready"}}}}}},
        },
        "tests/runtime",
    )
    return cfg.arms


@pytest.fixture(scope="module")
def kin(arms) -> Kinematics:
    return Kinematics(arms)


def rotation_angle(R: np.ndarray) -> float:
    return float(np.arccos(np.clip((np.trace(R) - 1) / 2, -1.0, 1.0)))


def test_ready_tcp_of_each_arm_is_in_front_of_its_base_pointing_down(kin):
    left, right = kin.tcp_pose("left", limits.Q_READY), kin.tcp_pose("right", limits.Q_READY)
    # Bases at y = -0.6 (facing +y) and y = +0.6 (facing -y); the ready TCP is 0.307 m ahead, 0.487 m up.
    assert np.allclose(left[:3, 3], [0.0, -0.6 + 0.3069, 0.4869], atol=1e-3)
    assert np.allclose(right[:3, 3], [0.0, 0.6 - 0.3069, 0.4869], atol=1e-3)
    assert np.allclose(left[:3, 2], [0, 0, -1], atol=1e-6) and np.allclose(right[:3, 2], [0, 0, -1], atol=1e-6)


def test_ik_round_trips_fk_within_tolerance_and_limits(kin):
    rng = np.random.default_rng(3)
    pos_tol, rot_tol = 1e-3, np.radians(1.0)
    solved = 0
    for _ in range(40):
        q_true = rng.uniform(limits.Q_MIN + 0.3, limits.Q_MAX - 0.3)
        X = kin.tcp_pose("left", q_true)
        seed = np.clip(q_true + rng.normal(0.0, 0.3, 7), limits.Q_MIN, limits.Q_MAX)
        q = kin.solve_ik("left", X, seed, pos_tol, rot_tol)
        if q is None:
            continue
        solved += 1
        X_q = kin.tcp_pose("left", q)
        assert np.linalg.norm(X_q[:3, 3] - X[:3, 3]) <= pos_tol
        assert rotation_angle(X_q[:3, :3].T @ X[:3, :3]) <= rot_tol + 1e-9
        assert np.all(q >= limits.Q_MIN) and np.all(q <= limits.Q_MAX)
    assert solved >= 38


def test_ik_reports_an_unreachable_target_as_none(kin):
    X = np.eye(4)
    X[:3, 3] = [0.0, 0.9, 0.5]  # 1.5 m from the left base: beyond the Panda's ~0.85 m reach
    assert kin.solve_ik("left", X, limits.Q_READY) is None


def test_jacobian_matches_finite_differences_of_fk(kin):
    q = limits.Q_READY + 0.1
    J = kin.jacobian("right", q)
    eps = 1e-6
    for i in range(7):
        dq = np.zeros(7)
        dq[i] = eps
        X_plus, X_minus = kin.tcp_pose("right", q + dq), kin.tcp_pose("right", q - dq)
        assert np.allclose((X_plus[:3, 3] - X_minus[:3, 3]) / (2 * eps), J[3:, i], atol=1e-5)


def test_link_poses_and_visuals_draw_the_robot_from_joints(kin):
    poses = kin.link_poses("left", limits.Q_READY, 0.08)
    visuals = kin.link_visuals()
    assert set(visuals) == {"left", "right"} and set(visuals["left"]) == set(poses)
    assert all(v.mesh_path.is_file() for links in visuals.values() for vs in links.values() for v in vs)
    assert np.allclose(poses["panda_link0"][:3, 3], [0.0, -0.6, 0.0])
    fingers = poses["panda_leftfinger"][:3, 3], poses["panda_rightfinger"][:3, 3]
    assert np.linalg.norm(fingers[0] - fingers[1]) == pytest.approx(0.08, abs=1e-9)
    assert np.allclose(kin.link_poses("left", np.r_[limits.Q_READY, 0.04, 0.04])["panda_hand"], poses["panda_hand"])
    with pytest.raises(ValueError, match="7 \\(arm\\) or 9"):
        kin.link_poses("left", np.zeros(5))
    with pytest.raises(KeyError, match="unknown arm 'middle'"):
        kin.tcp_pose("middle", limits.Q_READY)


def test_drake_inverse_kinematics_solves_where_the_descent_stalls():
    """Targets far from the seed: the constrained Drake IK finds solutions the local descent misses,
    within the tolerances and the joint limits."""
    from pydrake.math import RigidTransform

    from hw.config import ArmConfig, Pose

    kin = Kinematics([ArmConfig(name="left", base=Pose())])
    rng = np.random.default_rng(1)
    rescued = 0
    for _ in range(30):
        q = np.clip(limits.Q_READY + rng.normal(0, 0.8, 7), limits.Q_MIN + 0.01, limits.Q_MAX - 0.01)
        X = kin.tcp_pose("left", q)
        seed = limits.Q_READY
        if kin._descend("left", RigidTransform(X), seed, 1e-3, np.radians(1)) is not None:
            continue
        sol = kin._optimise("left", RigidTransform(X), seed, 1e-3, np.radians(1))
        if sol is not None:
            rescued += 1
            assert np.all(sol >= limits.Q_MIN) and np.all(sol <= limits.Q_MAX)
            assert np.linalg.norm(kin.tcp_pose("left", sol)[:3, 3] - X[:3, 3]) <= 1e-3
    assert rescued >= 1
