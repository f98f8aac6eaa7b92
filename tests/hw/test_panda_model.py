"""The Panda model: two copies load with datasheet limits, identified inertias, 9 actuators each, and
the ready pose's forward kinematics matches the Panda's published (Craig) DH parameters."""
from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.framework import DiagramBuilder

from hw.panda import limits
from hw.panda.inertia import PANDA_INERTIA
from hw.panda.model import ARM_JOINTS, FINGER_JOINTS, TCP_OFFSET_M, add_panda, tcp_frame


def two_pandas():
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(MultibodyPlantConfig(time_step=1e-3, discrete_contact_approximation="lagged"), builder)
    left = add_panda(plant, "left", RigidTransform([0.0, -0.6, 0.0]).GetAsMatrix4())
    right = add_panda(plant, "right", RigidTransform([0.0, 0.6, 0.0]).GetAsMatrix4())
    plant.Finalize()
    return plant, left, right


def dh_flange(q: np.ndarray) -> np.ndarray:
    """Panda flange pose in the base frame from Franka's published modified-DH table (a, d, alpha)."""
    a = [0.0, 0.0, 0.0, 0.0825, -0.0825, 0.0, 0.088, 0.0]
    d = [0.333, 0.0, 0.316, 0.0, 0.384, 0.0, 0.0, 0.107]
    alpha = [0.0, -np.pi / 2, np.pi / 2, np.pi / 2, -np.pi / 2, np.pi / 2, np.pi / 2, 0.0]
    theta = list(q) + [0.0]
    T = np.eye(4)
    for ai, di, al, th in zip(a, d, alpha, theta):
        ca, sa, ct, st = np.cos(al), np.sin(al), np.cos(th), np.sin(th)
        T = T @ np.array([[ct, -st, 0, ai], [st * ca, ct * ca, -sa, -di * sa], [st * sa, ct * sa, ca, di * ca], [0, 0, 0, 1]])
    return T


def test_two_pandas_give_18_actuated_joints_with_coupled_fingers():
    plant, left, right = two_pandas()
    assert plant.num_positions() == 18 and plant.num_velocities() == 18
    assert plant.num_actuators() == 18
    assert plant.GetModelInstanceName(left) == "left" and plant.GetModelInstanceName(right) == "right"
    assert plant.num_constraints() == 2  # the <mimic> finger of each hand became a coupler


def test_datasheet_limits_replace_the_urdf_hard_limits():
    plant, left, _ = two_pandas()
    for i, name in enumerate(ARM_JOINTS):
        joint = plant.GetJointByName(name, left)
        assert joint.position_lower_limits()[0] == limits.Q_MIN[i]
        assert joint.position_upper_limits()[0] == limits.Q_MAX[i]
        assert joint.velocity_upper_limits()[0] == limits.DQ_MAX[i]
        assert plant.GetJointActuatorByName(f"{name}_actuator", left).effort_limit() == limits.TAU_MAX[i]
    for name in FINGER_JOINTS:
        joint = plant.GetJointByName(name, left)
        assert (joint.position_lower_limits()[0], joint.position_upper_limits()[0]) == (0.0, limits.FINGER_MAX)


def test_inertias_are_the_identified_values_not_the_placeholders():
    plant, left, _ = two_pandas()
    context = plant.CreateDefaultContext()
    for link, expected in PANDA_INERTIA.items():
        body = plant.GetBodyByName(link, left)
        M = body.CalcSpatialInertiaInBodyFrame(context)
        assert np.isclose(M.get_mass(), expected.mass)
        assert np.allclose(M.get_com(), expected.com)
        I_com = M.Shift(M.get_com()).CalcRotationalInertia().CopyToFullMatrix3()
        assert np.allclose(np.diag(I_com), expected.inertia[:3], atol=1e-9)
        assert not np.allclose(np.diag(I_com), 0.1)  # the URDF's placeholder
    hand = plant.GetBodyByName("panda_hand", left).default_mass()
    fingers = [plant.GetBodyByName(f, left).default_mass() for f in ("panda_leftfinger", "panda_rightfinger")]
    assert np.isclose(hand, 0.73) and np.allclose(fingers, 0.015)


def test_ready_pose_fk_matches_the_published_dh_model():
    plant, left, _ = two_pandas()
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, left, np.r_[limits.Q_READY, 0.04, 0.04])
    X_WB = plant.GetFrameByName("panda_link0", left).CalcPoseInWorld(context)
    X_BF = X_WB.inverse() @ plant.GetFrameByName("panda_link8", left).CalcPoseInWorld(context)
    X_BT = X_WB.inverse() @ tcp_frame(plant, left).CalcPoseInWorld(context)
    dh = dh_flange(limits.Q_READY)
    assert np.allclose(X_BF.GetAsMatrix4(), dh, atol=1e-6)
    # Flange ~0.307 m forward, ~0.59 m up; the TCP 0.1034 m below it pointing straight down, as
    # franka's O_T_EE at the ready pose (x = 0.307, z = 0.487, R = diag(1, -1, -1)).
    assert np.allclose(dh[:3, 3], [0.3069, 0.0, 0.5903], atol=1e-3)
    assert np.allclose(X_BT.translation(), dh[:3, 3] - [0.0, 0.0, TCP_OFFSET_M], atol=1e-6)
    assert np.allclose(X_BT.rotation().matrix(), np.diag([1.0, -1.0, -1.0]), atol=1e-6)
