"""The one interface the controller needs from a robot, simulated or real.

Lifecycle: construct from the config, `start()`, then per control tick `read()` every arm,
`command()`/`gripper()` as needed, `wait_tick()`; `close()` at the end (always, also after an
error). The controller never calls anything outside this interface. Simulator ground truth
(object poses, contacts) is reachable only through `truth()`, which real robots return None for;
only the verdict and the oracle skills may use it.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from hw.types import ArmHealth, ArmState, Frame, GripperCommand, JointCommand


class ArmFault(RuntimeError):
    """A real arm stopped: a reflex or a refused set point (`faults`, by name). Raised once, by the next
    `read()` of that arm; from then on its reads give the last state and its commands are dropped, so the
    controller can still halt the other arm. Nothing recovers by itself."""

    def __init__(self, arm: str, faults: tuple[str, ...], message: str) -> None:
        super().__init__(message)
        self.arm = arm
        self.faults = faults


class ArmLost(ArmFault):
    """The process that drives an arm is gone (its liveliness token vanished, or it went silent)."""


@dataclass(frozen=True)
class Contact:
    body_a: str
    body_b: str
    force_n: float  # magnitude of the contact force


class GroundTruth(ABC):
    """Simulator-only knowledge. Never used by the controller or the perception path."""

    @abstractmethod
    def object_poses(self) -> dict[str, np.ndarray]:
        """World pose (4x4) of every free object body, by name."""

    @abstractmethod
    def contacts(self) -> list[Contact]:
        """Contacts between named bodies at the current instant."""

    @abstractmethod
    def body_pose(self, body: str) -> np.ndarray:
        """World pose (4x4) of any body of the plant, by its scoped name (e.g. 'left/panda_hand')."""


class Backend(ABC):
    arms: tuple[str, ...]

    @abstractmethod
    def start(self) -> None:
        """Bring the robot to a state where reads and commands are valid."""

    @abstractmethod
    def read(self, arm: str) -> ArmState: ...

    @abstractmethod
    def command(self, arm: str, cmd: JointCommand) -> None:
        """Set the joint set point the arm's impedance loop tracks from the next tick on."""

    @abstractmethod
    def gripper(self, arm: str, cmd: GripperCommand) -> None: ...

    @abstractmethod
    def health(self, arm: str) -> ArmHealth:
        """Whether the arm is tracking fresh set points or holding because the commands went stale."""

    @abstractmethod
    def wait_tick(self) -> None:
        """Block until the next control tick (the sim advances its plant by one control period)."""

    @abstractmethod
    def time(self) -> float:
        """Seconds since start on the robot's clock (sim time in the sim)."""

    @abstractmethod
    def cameras(self) -> tuple[str, ...]: ...

    @abstractmethod
    def frame(self, camera: str) -> Frame: ...

    def truth(self) -> GroundTruth | None:
        return None

    @abstractmethod
    def close(self) -> None:
        """Release the robot. Must be safe to call more than once."""
