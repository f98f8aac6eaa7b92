"""Franka Emika Panda datasheet limits (FCI documentation, "Limits for Panda").

These bound every commanded motion. The config may tighten them, never loosen them.
"""
from __future__ import annotations

import numpy as np

ARM_DOF = 7

Q_MIN = np.array([-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973])
Q_MAX = np.array([2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973])
DQ_MAX = np.array([2.1750, 2.1750, 2.1750, 2.1750, 2.6100, 2.6100, 2.6100])
DDQ_MAX = np.array([15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0])
DDDQ_MAX = np.array([7500.0, 3750.0, 5000.0, 6250.0, 7500.0, 10000.0, 10000.0])
TAU_MAX = np.array([87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0])

FINGER_MAX = 0.04  # m, each finger; the hand opens to 0.08 m
GRIPPER_WIDTH_MAX = 2 * FINGER_MAX
GRIPPER_FORCE_MAX = 140.0  # N, the Franka Hand's peak grasping force (70 N continuous)
GRIPPER_SPEED_MAX = 0.2  # m/s, Franka Hand maximum finger speed (width rate)

# The "ready" pose of the Panda (the posture franka_ros / libfranka examples start from).
Q_READY = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])
