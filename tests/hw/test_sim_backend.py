"""The sim backend through its hardware-shaped interface: holding a pose under gravity, the watchdog,
a force-capped grasp that lifts a box without slip, cameras with labels, and clear errors."""
from __future__ import annotations

import numpy as np
import pytest

from hw.panda import limits
from hw.sim.backend import SimBackend
from hw.types import GripperCommand, JointCommand
from runtime.kinematics import Kinematics
from runtime.registry import make_backend

BOX_XY = (0.0, -0.25)  # on the table under the left arm's ready TCP


def started(cfg, pieces=None) -> SimBackend:
    backend = make_backend(cfg, pieces)
    backend.start()
    return backend


def test_holds_the_ready_pose_under_gravity_within_a_millimetre_for_two_seconds(sim):
    backend = started(sim.robot_config())
    truth = backend.truth()
    assert set(backend.arms) == {"left", "right"}
    start = {a: truth.body_pose(f"{a}/panda_hand")[:3, 3] for a in backend.arms}
    worst = 0.0
    q_ready = {a: backend.read(a).q.copy() for a in backend.arms}
    # Open and close the grippers meanwhile: the fingers' motion disturbs the arms.
    backend.gripper("left", GripperCommand(0.0, 70.0))
    while backend.time() < 2.0:
        sim.hold_for(backend, 0.1, q_ready)
        for a in backend.arms:
            worst = max(worst, float(np.linalg.norm(truth.body_pose(f"{a}/panda_hand")[:3, 3] - start[a])))
    assert backend.time() == pytest.approx(2.0, abs=1e-6)
    assert worst < 1e-3
    assert backend.read("left").gripper_width < 0.005  # closed meanwhile (no object in between)
    assert np.allclose(backend.read("left").q, limits.Q_READY, atol=1e-3)
    backend.close()
    backend.close()  # safe twice


def test_stale_set_points_hold_the_arm_where_it_was(sim):
    cfg = sim.robot_config()
    backend = started(cfg)
    assert backend.health("left").stale  # nothing commanded yet: holding
    sim.hold_for(backend, 0.1)
    assert not backend.health("left").stale
    q_start = backend.read("left").q.copy()
    far = q_start.copy()
    far[0] += 0.5
    backend.command("left", JointCommand(far, np.zeros(7)))  # one set point, then the stream stops
    timeout = cfg.controller.command_timeout_s
    while backend.time() < 0.1 + timeout * 0.9:
        backend.wait_tick()
    assert not backend.health("left").stale
    while backend.time() < 1.0:
        backend.wait_tick()
    health = backend.health("left")
    assert health.stale and health.command_age_s > 0.8
    q_mid = backend.read("left").q.copy()
    while backend.time() < 1.5:
        backend.wait_tick()
    q_end = backend.read("left")
    assert q_start[0] + 0.005 < q_end.q[0] < far[0] - 0.2  # moved some way, then stopped short of the target
    assert np.allclose(q_end.q, q_mid, atol=1e-4) and np.abs(q_end.dq).max() < 1e-3
    backend.command("left", JointCommand(q_end.q, np.zeros(7)))
    assert not backend.health("left").stale


def grasp_and_lift(sim, force_n: float, mass_kg: float):
    """Close on a 5 cm box with `force_n`, lift it 17.5 cm and hold it 1 s. Returns the backend, the box's
    slip in the hand (m), its height gain (m) and the per-finger contact forces (N) while held."""
    cfg = sim.robot_config()
    box = sim.box_body("box", 0.05, mass_kg, (*BOX_XY, 0.025))
    backend = started(cfg, [box])
    kin = Kinematics(cfg.arms)
    R = kin.tcp_pose("left", backend.read("left").q)[:3, :3]

    def over_box(z: float) -> np.ndarray:
        X = np.eye(4)
        X[:3, :3], X[:3, 3] = R, (*BOX_XY, z)
        return X

    q_pre = kin.solve_ik("left", over_box(0.15), backend.read("left").q)
    q_grasp = kin.solve_ik("left", over_box(0.025), q_pre)
    q_lift = kin.solve_ik("left", over_box(0.20), q_grasp)
    sim.move_joints(backend, "left", q_pre, 0.8)
    sim.move_joints(backend, "left", q_grasp, 0.8)
    backend.gripper("left", GripperCommand(0.0, force_n))
    sim.hold_for(backend, 0.6)
    truth = backend.truth()
    z0 = truth.object_poses()["box"][2, 3]
    in_hand0 = np.linalg.inv(truth.body_pose("left/panda_hand")) @ truth.object_poses()["box"]
    sim.move_joints(backend, "left", q_lift, 1.0)
    sim.hold_for(backend, 1.0)
    in_hand1 = np.linalg.inv(truth.body_pose("left/panda_hand")) @ truth.object_poses()["box"]
    slip = float(np.linalg.norm(in_hand1[:3, 3] - in_hand0[:3, 3]))
    forces = {c.body_b: c.force_n for c in truth.contacts() if c.body_a == "box"}
    return backend, slip, truth.object_poses()["box"][2, 3] - z0, forces


def test_gripper_closes_on_a_box_and_lifts_it_without_slip(sim):
    backend, slip, lift, forces = grasp_and_lift(sim, force_n=70.0, mass_kg=0.3)
    state = backend.read("left")
    assert lift > 0.17 and slip < 2e-3
    assert abs(state.gripper_width - 0.05) < 1e-3  # stopped on the box
    assert set(forces) == {"left/panda_leftfinger", "left/panda_rightfinger"}  # off the table, in the hand
    assert state.gripper_force == pytest.approx(70.0, rel=0.05)


def test_contact_forces_are_those_of_the_reads_tick_when_asked_before_the_next(sim):
    """`tau_ext` / `gripper_force` are worked out only when asked: a state read, then asked before the next
    tick, gives what an eager read would have; once asked, the value stays with the state."""
    backend, *_ = grasp_and_lift(sim, force_n=70.0, mass_kg=0.3)
    lazy, asked = backend.read("left"), backend.read("left")
    force, tau = asked.gripper_force, asked.tau_ext.copy()
    assert lazy.gripper_force == force and np.array_equal(lazy.tau_ext, tau)
    assert np.linalg.norm(tau) > 0.1  # the held box's weight pulls on the arm
    sim.hold_for(backend, 0.1)
    assert asked.gripper_force == force and np.array_equal(asked.tau_ext, tau)


def test_gripper_never_squeezes_harder_than_max_force(sim):
    backend, slip, lift, forces = grasp_and_lift(sim, force_n=20.0, mass_kg=0.1)
    assert lift > 0.17 and slip < 2e-3
    assert backend.read("left").gripper_force == pytest.approx(20.0, rel=0.05)
    # Each finger's contact force: the 20 N squeeze plus its share of the weight (friction).
    weight_share = 0.1 * 9.81 / 2
    assert all(f < np.hypot(20.0, weight_share) * 1.05 for f in forces.values())


def test_camera_frame_has_the_configured_shape_and_labels_the_pieces(sim):
    camera = {"name": "overhead", "position": [0.55, 0.0, 0.75], "look_at": [0.0, 0.0, 0.05], "width": 160,
              "height": 120, "fov_y_deg": 60.0, "depth_range_m": [0.1, 3.0]}
    boxes = [sim.box_body("box_a", 0.05, 0.2, (0.0, -0.25, 0.025)), sim.box_body("box_b", 0.04, 0.2, (0.0, 0.25, 0.02))]
    backend = started(sim.robot_config(scene={"cameras": [camera]}), boxes)
    assert backend.cameras() == ("overhead",)
    frame = backend.frame("overhead")
    assert frame.rgb.shape == (120, 160, 3) and frame.rgb.dtype == np.uint8
    assert frame.depth.shape == (120, 160) and frame.depth.dtype == np.float32
    assert frame.labels.shape == (120, 160)
    K = frame.intrinsics.matrix()
    assert (frame.intrinsics.width, frame.intrinsics.height) == (160, 120)
    assert K[1, 1] == pytest.approx(60 / np.tan(np.radians(30)))
    seen = {frame.label_names.get(int(v)) for v in np.unique(frame.labels)}
    # Only the object parts are named classes (what a segmentation gives); robots and table are not parts.
    assert seen - {None} == {"box_a", "box_b"}
    assert set(frame.label_names.values()) == {"box_a", "box_b"}
    assert len(np.unique(frame.labels)) > 3, "robot links and the table still render (unnamed labels)"
    # The depth at box_a's pixels is the distance along the optical axis to its top face.
    label_a = next(k for k, v in frame.label_names.items() if v == "box_a")
    rows, cols = np.nonzero(frame.labels == label_a)
    pixel = np.stack([cols + 0.5, rows + 0.5, np.ones_like(rows)]).astype(float)
    rays = np.linalg.inv(K) @ pixel
    points_W = frame.X_WC[:3, :3] @ (rays * frame.depth[rows, cols]) + frame.X_WC[:3, 3:4]
    assert np.all(np.abs(points_W[0] - 0.0) < 0.03) and np.all(np.abs(points_W[1] + 0.25) < 0.03)
    assert np.all((points_W[2] > -0.002) & (points_W[2] < 0.052))
    with pytest.raises(KeyError, match="unknown camera 'side'"):
        backend.frame("side")


def test_colour_image_is_the_frames_colour_at_a_lower_resolution(sim):
    camera = {"name": "overhead", "position": [0.55, 0.0, 0.75], "look_at": [0.0, 0.0, 0.05], "width": 160,
              "height": 120, "fov_y_deg": 60.0, "depth_range_m": [0.1, 3.0]}
    backend = started(sim.robot_config(scene={"cameras": [camera]}), [sim.box_body("box", 0.05, 0.2, (0.0, -0.25, 0.025))])
    frame = backend.frame("overhead")
    assert np.array_equal(backend.colour_image("overhead", 1.0).rgb, frame.rgb)
    half = backend.colour_image("overhead", 0.5)
    assert half.rgb.shape == (60, 80, 3) and (half.intrinsics.width, half.intrinsics.height) == (80, 60)
    assert half.intrinsics.matrix()[1, 1] == pytest.approx(frame.intrinsics.matrix()[1, 1] / 2)
    assert np.array_equal(half.X_WC, frame.X_WC)
    downsampled = frame.rgb.reshape(60, 2, 80, 2, 3).mean(axis=(1, 3))
    assert np.abs(downsampled - half.rgb).mean() < 8.0  # the same view (edges aside)
    with pytest.raises(KeyError, match="unknown camera 'side'"):
        backend.colour_image("side", 0.5)


def test_bad_commands_are_refused_with_the_reason(sim):
    backend = make_backend(sim.robot_config())
    with pytest.raises(RuntimeError, match="start"):
        backend.read("left")
    backend.start()
    with pytest.raises(KeyError, match="unknown arm 'middle'"):
        backend.read("middle")
    with pytest.raises(ValueError, match="shape \\(7,\\)"):
        backend.command("left", JointCommand(np.zeros(6), np.zeros(6)))
    with pytest.raises(ValueError, match="max_force"):
        backend.gripper("left", GripperCommand(0.02, 500.0))
    with pytest.raises(ValueError, match="width"):
        backend.gripper("left", GripperCommand(0.2, 50.0))


def test_object_pieces_start_one_on_each_robots_side_and_rest_on_the_table(sim, tmp_path):
    import manifold3d as mf

    from objects import ObjectSpec, load_asset
    from objects.geometry import to_trimesh

    cylinder = mf.Manifold.cylinder(0.10, 0.03, 0.03, 48, True)  # cut in two by the plane z = 0.01
    paths = [tmp_path / "bottom.obj", tmp_path / "top.obj"]
    for solid, path in zip(cylinder.split_by_plane((0.0, 0.0, 1.0), 0.01)[::-1], paths):
        to_trimesh(solid).export(path)
    asset = load_asset(ObjectSpec(piece_files=paths), tmp_path / "cache")
    backend = started(sim.robot_config(), list(asset.pieces))
    sim.hold_for(backend, 0.5)
    truth = backend.truth()
    poses = truth.object_poses()
    assert set(poses) == {"piece_0", "piece_1"}
    for name, side_y in (("piece_0", -0.25), ("piece_1", 0.25)):  # under the left / right ready TCP
        com = poses[name][:3, :3] @ asset.piece(name).com + poses[name][:3, 3]
        assert np.allclose(com[:2], [0.0, side_y], atol=0.02)
        touching = {c.body_b for c in truth.contacts() if c.body_a == name} | {
            c.body_a for c in truth.contacts() if c.body_b == name
        }
        assert touching == {"table"}
    q_before = {n: X.copy() for n, X in poses.items()}
    sim.hold_for(backend, 0.3)
    for name, X in truth.object_poses().items():  # at rest
        assert np.linalg.norm(X[:3, 3] - q_before[name][:3, 3]) < 1e-3
