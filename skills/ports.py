"""The runtime's parts a `SkillContext` is made of, as the skills see them: structural types (the
runtime's Controller, Kinematics and Recorder satisfy them without importing anything from here), so the
skills depend on what they use, not on the runtime above them."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Protocol

import numpy as np

from hw.types import ArmState, Frame


class TrajectoryState(Protocol):
    """One arm's trajectory towards its goal (runtime/trajectory.py)."""

    q: np.ndarray  # the joint set point it sends now
    finished: bool  # it has reached its goal


class Robot(Protocol):
    """The arms as the control loop presents them (runtime/controller.py): the measured state at the last
    read, the trajectories, goals, the grippers, camera frames."""

    now: float  # the robot's clock (s) at the last read
    dt: float  # the control period (s)
    measured: Mapping[str, ArmState]
    traj: Mapping[str, TrajectoryState]

    def move_to(self, arm: str, q: np.ndarray, speed: float = 1.0, accel: float | None = None) -> bool: ...

    def set_gripper(self, arm: str, width: float, max_force: float | None = None) -> None: ...

    def arrived(self, arm: str, tol: float = 2e-3) -> bool: ...

    def frame(self, camera: str) -> Frame: ...


class Kinematics(Protocol):
    """Both arms' kinematics (runtime/kinematics)."""

    def tcp_pose(self, arm: str, q: np.ndarray) -> np.ndarray: ...

    def jacobian(self, arm: str, q: np.ndarray) -> np.ndarray: ...

    def link_poses(self, arm: str, q: np.ndarray) -> dict[str, np.ndarray]: ...

    def solve_ik(self, arm: str, X_WG_target: np.ndarray, q_seed: np.ndarray, pos_tol: float,
                 rot_tol: float) -> np.ndarray | None: ...


class Recorder(Protocol):
    """The run's recording (runtime/recorder.py)."""

    def log(self, path: str, archetype: Any) -> None: ...

    def scalars(self, path: str, values: np.ndarray | float) -> None: ...

    def image(self, frame: Frame) -> None: ...

    def event(self, text: str, level: str = "INFO") -> None: ...


@dataclass(frozen=True)
class IkTolerance:
    """How close an IK solution must put the TCP to its target."""

    position_m: float
    orientation_rad: float
