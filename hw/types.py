"""Plain data exchanged between the controller and any backend (sim or hardware)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class ArmState:
    """What one arm reports each tick. Joint order is the Panda's q1..q7."""

    q: np.ndarray  # (7,) rad
    dq: np.ndarray  # (7,) rad/s
    gripper_width: float  # m, distance between the fingers
    gripper_speed: float  # m/s, rate of change of the width
    tau_ext: np.ndarray | None = None  # (7,) N*m estimated external torque, where the robot knows it
    gripper_force: float | None = None  # N, squeezing force the hand applies, where known


@dataclass(frozen=True)
class JointCommand:
    """A joint-space set point for one arm: the robot's own joint impedance loop tracks it."""

    q: np.ndarray  # (7,) rad
    dq: np.ndarray  # (7,) rad/s


@dataclass(frozen=True)
class ArmHealth:
    """The backend's view of one arm's command stream. `stale`: the last joint set point is older than
    the controller's command timeout (or none came yet), so the robot is holding the arm where it was."""

    stale: bool
    command_age_s: float  # seconds since the last `command()`; inf if none came yet


@dataclass(frozen=True)
class GripperCommand:
    """Move the fingers towards `width` (m), never squeezing harder than `max_force` (N)."""

    width: float
    max_force: float


@dataclass(frozen=True)
class CameraIntrinsics:
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    def matrix(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class Frame:
    """One RGB-D frame. `X_WC` is the camera pose in the world (4x4), camera looking along +z,
    x right, y down (the OpenCV convention). `labels` holds a per-pixel segment id where the
    source provides one (the sim's label image, or a segmentation model on hardware)."""

    camera: str
    time: float
    rgb: np.ndarray  # (H, W, 3) uint8
    depth: np.ndarray  # (H, W) float32 metres, 0 or inf where nothing was measured
    intrinsics: CameraIntrinsics
    X_WC: np.ndarray  # (4, 4)
    labels: np.ndarray | None = None  # (H, W) int32
    label_names: dict[int, str] = field(default_factory=dict)
