"""Plain data exchanged between the controller and any backend (sim or hardware)."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np


class ContactReading:
    """An arm's estimated external joint torques and its hand's squeeze, worked out on first use.

    In the sim they come from the plant's contact forces, which cost more than the rest of a read and
    which most ticks nobody asks for; `compute` is called at most once. `known` wraps values a robot
    reports anyway."""

    __slots__ = ("_compute", "_value")

    def __init__(self, compute: Callable[[], tuple[np.ndarray | None, float | None]]) -> None:
        self._compute = compute
        self._value: tuple[np.ndarray | None, float | None] | None = None

    @classmethod
    def known(cls, tau_ext: np.ndarray | None, gripper_force: float | None) -> "ContactReading":
        reading = cls(lambda: (tau_ext, gripper_force))
        reading.value()
        return reading

    def value(self) -> tuple[np.ndarray | None, float | None]:
        if self._value is None:
            self._value = self._compute()
        return self._value


NO_CONTACT_READING = ContactReading.known(None, None)


@dataclass(frozen=True)
class ArmState:
    """What one arm reports each tick. Joint order is the Panda's q1..q7. `tau_ext` and `gripper_force`
    come from `contact`, only when a reader asks for them."""

    q: np.ndarray  # (7,) rad
    dq: np.ndarray  # (7,) rad/s
    gripper_width: float  # m, distance between the fingers
    gripper_speed: float  # m/s, rate of change of the width
    contact: ContactReading = field(default=NO_CONTACT_READING, repr=False, compare=False)

    @property
    def tau_ext(self) -> np.ndarray | None:
        """(7,) N*m estimated external torque, where the robot knows it."""
        return self.contact.value()[0]

    @property
    def gripper_force(self) -> float | None:
        """N, squeezing force the hand applies, where known."""
        return self.contact.value()[1]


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


@dataclass(frozen=True)
class ColourImage:
    """A colour-only camera image, without depth or labels: what a recording shows of a camera between
    the frames perception takes (cheaper to render, at a resolution of its own)."""

    camera: str
    time: float
    rgb: np.ndarray  # (H, W, 3) uint8
    intrinsics: CameraIntrinsics
    X_WC: np.ndarray  # (4, 4), as in `Frame`
