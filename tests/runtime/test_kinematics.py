"""The controller's kinematic model: FK agrees with the sim plant, the fast TCP queries agree with
Drake's plain ones, IK round-trips FK within tolerance and the joint limits, the reach bound never rejects a
reachable pose, the Jacobian matches finite differences, and links can be drawn from joints."""
from __future__ import annotations

import numpy as np
import pytest

from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.tree import JacobianWrtVariable

from hw.config import ArmConfig, Pose
from hw.panda import limits
from runtime.config.loader import validate_config
from runtime.kinematics import IK_STALL_WINDOW, Kinematics, _stalled, rotation_vector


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


def ik_round_trips(kin, arm: str, rng, tries: int, sample_range, q_min, q_max, pos_tol: float,
                   rot_tol: float) -> int:
    """IK from a perturbed seed back to the TCP pose of random joints drawn in `sample_range`: every solution
    within the tolerances and `q_min`/`q_max`; returns how many were solved."""
    solved = 0
    for _ in range(tries):
        q_true = rng.uniform(*sample_range)
        X = kin.tcp_pose(arm, q_true)
        q = kin.solve_ik(arm, X, np.clip(q_true + rng.normal(0.0, 0.3, 7), q_min, q_max), pos_tol, rot_tol)
        if q is None:
            continue
        solved += 1
        X_q = kin.tcp_pose(arm, q)
        assert np.linalg.norm(X_q[:3, 3] - X[:3, 3]) <= pos_tol
        assert rotation_angle(X_q[:3, :3].T @ X[:3, :3]) <= rot_tol + 1e-9
        assert np.all(q >= q_min) and np.all(q <= q_max)
    return solved


def test_ik_round_trips_fk_within_tolerance_and_limits(kin):
    solved = ik_round_trips(kin, "left", np.random.default_rng(3), 40, (limits.Q_MIN + 0.3, limits.Q_MAX - 0.3),
                            limits.Q_MIN, limits.Q_MAX, 1e-3, np.radians(1.0))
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
    kin = Kinematics([ArmConfig(name="left", base=Pose())])
    rng = np.random.default_rng(1)
    rescued = 0
    for _ in range(30):
        q = np.clip(limits.Q_READY + rng.normal(0, 0.8, 7), limits.Q_MIN + 0.01, limits.Q_MAX - 0.01)
        X = kin.tcp_pose("left", q)
        seed = limits.Q_READY
        if kin._descend("left", X, seed, 1e-3, np.radians(1)) is not None:
            continue
        sol = kin._optimise("left", X, seed, 1e-3, np.radians(1))
        if sol is not None:
            rescued += 1
            assert np.all(sol >= limits.Q_MIN) and np.all(sol <= limits.Q_MAX)
            assert np.linalg.norm(kin.tcp_pose("left", sol)[:3, 3] - X[:3, 3]) <= 1e-3
    assert rescued >= 1


@pytest.fixture(scope="module")
def tilted() -> Kinematics:
    """One arm on a base turned about all three axes and the episode's tightened joint range, so that no
    term of the chain (base pose, joint frames, TCP offset, limits) hides behind an identity."""
    margin = 0.01
    return Kinematics([ArmConfig(name="arm", base=Pose(xyz=[0.1, -0.2, 0.3], rpy_deg=[20, -35, 110]))],
                      limits.Q_MIN + margin, limits.Q_MAX - margin)


def drake_tcp_pose_and_jacobian(kin: Kinematics, arm: str, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    plant, ctx, tcp = kin._plant, kin._ctx, kin._tcp[arm]
    kin._set(arm, q)
    J = plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, tcp, np.zeros(3), plant.world_frame(),
                                          plant.world_frame())
    start = plant.GetJointByName("panda_joint1", kin._instances[arm]).velocity_start()
    return tcp.CalcPoseInWorld(ctx).GetAsMatrix4(), J[:, start:start + 7]


@pytest.mark.parametrize("arm", ["left", "right"])
def test_fast_tcp_pose_and_jacobian_agree_with_drake(kin, tilted, arm):
    rng = np.random.default_rng(5)
    for model, name in ((kin, arm), (tilted, "arm")):
        for _ in range(100):
            q = rng.uniform(limits.Q_MIN, limits.Q_MAX)
            X, J = drake_tcp_pose_and_jacobian(model, name, q)
            assert np.abs(model.tcp_pose(name, q) - X).max() < 1e-12
            assert np.abs(model.jacobian(name, q) - J).max() < 1e-12


def test_rotation_vector_agrees_with_drake_also_near_zero_and_pi():
    rng = np.random.default_rng(6)
    near_zero = np.logspace(-12, -1, 50)
    for angle in np.r_[rng.uniform(0, np.pi, 200), np.pi - near_zero, near_zero, 0.0, np.pi]:
        R = rotation_about(rng.normal(size=3), angle)
        vector, got = rotation_vector(R.matrix())
        aa = R.ToAngleAxis()
        assert got == pytest.approx(aa.angle(), abs=1e-12)
        assert np.abs(vector - aa.axis() * aa.angle()).max() < 1e-9


def rotation_about(axis: np.ndarray, angle: float) -> RotationMatrix:
    return RotationMatrix(AngleAxis(angle, axis / np.linalg.norm(axis)))


def random_pose_within(X: np.ndarray, pos_tol: float, rot_tol: float, rng: np.random.Generator) -> np.ndarray:
    """A pose the IK would accept for target `X`: at most `pos_tol` and `rot_tol` away (here: on the edge)."""
    out = X.copy()
    out[:3, :3] = rotation_about(rng.normal(size=3), rot_tol).matrix() @ X[:3, :3]
    offset = rng.normal(size=3)
    out[:3, 3] += pos_tol * offset / np.linalg.norm(offset)
    return out


def test_reach_bound_never_rejects_a_reachable_pose(kin, tilted):
    """FK of random joints within the limits, and poses within the tolerances of them, are never rejected;
    joints near the configuration that stretches the arm farthest test the bound where it is tight."""
    rng = np.random.default_rng(7)
    for model, arm in ((kin, "left"), (tilted, "arm")):
        reach, q_min, q_max = model._reach[arm], model._q_min, model._q_max
        q4_stretched = q4_farthest(model, arm)
        for i in range(6000):
            q = rng.uniform(q_min, q_max)
            if i % 2:
                q[3] = np.clip(q4_stretched + rng.normal(0, 0.05), q_min[3], q_max[3])
            X = model.tcp_pose(arm, q)
            pos_tol, rot_tol = (0.0, 0.0) if i % 3 == 0 else (1e-3, np.radians(1.0))
            assert not reach.excludes(X, pos_tol, rot_tol)
            assert not reach.excludes(random_pose_within(X, pos_tol, rot_tol, rng), pos_tol, rot_tol)


def q4_farthest(model: Kinematics, arm: str) -> float:
    """The q4 that puts joint 6's origin farthest from the shoulder."""
    q4 = np.linspace(model._q_min[3], model._q_max[3], 301)
    origins = [model._tcp_models[arm].joint_origins(np.r_[0, 0, 0, v, 0, 0, 0])[0] for v in q4]
    d = [np.linalg.norm(o[5] - o[1]) for o in origins]
    return float(q4[int(np.argmax(d))])


def test_reach_bound_rejects_far_poses_without_iterating(kin, monkeypatch):
    reach = kin._reach["left"]
    assert 0.7 < reach.d_max_m < 0.73 and reach.d_min_m < 0.25  # the Panda's shoulder-to-joint-6 range
    monkeypatch.setattr(kin, "_descend", lambda *a: pytest.fail("iterated on a provably unreachable pose"))
    rng = np.random.default_rng(8)
    far = reach.d_max_m + reach.circle_radius_m + 0.01 + 1e-3 + np.radians(1) * 0.3
    for _ in range(50):
        R = rotation_about(rng.normal(size=3), rng.uniform(0, np.pi))
        direction = rng.normal(size=3)
        X = RigidTransform(R, reach.shoulder_W + far * direction / np.linalg.norm(direction)).GetAsMatrix4()
        X[:3, 3] += reach.wrist_behind_tcp_m * X[:3, 2]  # the wrist, not the TCP, at `far` from the shoulder
        assert kin.solve_ik("left", X, limits.Q_READY) is None


def test_ik_with_tightened_limits_and_precise_tolerances_stays_within_both(tilted):
    solved = ik_round_trips(tilted, "arm", np.random.default_rng(9), 30, (tilted._q_min, tilted._q_max),
                            tilted._q_min, tilted._q_max, 1e-4, np.radians(0.2))
    assert solved >= 27


def test_descent_gives_up_when_its_progress_cannot_reach_the_tolerance_in_time():
    window = IK_STALL_WINDOW
    assert not _stalled([50.0] * window, 200 - window)  # too early to judge
    assert _stalled([50.0] * (window + 1), 199 - window)  # no progress at all
    assert not _stalled(list(50.0 * 0.9 ** np.arange(window + 1)), 100)  # 10 % an iteration: in time
    assert _stalled(list(50.0 * 0.999 ** np.arange(window + 1)), 100)  # 0.1 % an iteration: ~3900 needed
    assert not _stalled(list(1.05 * 0.999 ** np.arange(window + 1)), 100)  # but 5 % away, it gets there


def test_an_identical_question_is_answered_from_the_memo_with_the_same_answer(arms, monkeypatch):
    fresh = Kinematics(arms)
    X = fresh.tcp_pose("left", limits.Q_READY + 0.2)
    q = fresh.solve_ik("left", X, limits.Q_READY)
    assert q is not None
    q[:] = 0.0  # the caller's copy: changing it changes nothing kept
    monkeypatch.setattr(fresh, "_descend", lambda *a: pytest.fail("solved again"))
    again = fresh.solve_ik("left", X, limits.Q_READY)
    np.testing.assert_allclose(fresh.tcp_pose("left", again), X, atol=2e-3)
    monkeypatch.undo()
    # another seed, arm or tolerance is another question
    other = fresh.solve_ik("left", X, limits.Q_READY + 0.01)
    assert other is not None and not np.array_equal(other, again)
