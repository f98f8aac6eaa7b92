"""What a bridge needs from the library that talks to one arm (franky, panda-py, the sim twin).

A driver starts holding the arm where it is, under the robot's own joint impedance loop; each tick the
bridge reads it and sets the target that loop tracks (the bridge's loop keeps the period). A reflex surfaces as
`DriverFault` with the reflexes' names, from `read` or `command`; the driver never recovers by itself."""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np


class DriverFault(RuntimeError):
    """The robot stopped itself (a reflex) or refused a command; `names` are the libfranka error names."""

    def __init__(self, names: tuple[str, ...], detail: str) -> None:
        super().__init__(f"{', '.join(names)}: {detail}")
        self.names = names
        self.detail = detail


@dataclass(frozen=True)
class Reading:
    time: float  # s, the robot's clock
    q: np.ndarray  # (7,) rad
    dq: np.ndarray  # (7,) rad/s
    tau_ext: np.ndarray  # (7,) N*m, estimated external torque
    gripper_width: float  # m
    gripper_speed: float  # m/s
    mode: str  # the robot mode: Move, Idle, Reflex, UserStopped, ...
    errors: tuple[str, ...]  # reflexes active now, by libfranka name


@dataclass(frozen=True)
class DriverInfo:
    driver: str  # franky | panda_py | twin
    library_version: str  # the library and the libfranka it bundles
    robot_version: str  # what the robot (or the gripper server) reports; '' where unknown
    host: str


class ArmDriver(ABC):
    @abstractmethod
    def start(self) -> DriverInfo:
        """Connect, start the joint impedance loop holding the measured position."""

    @abstractmethod
    def read(self) -> Reading: ...

    def time(self) -> float:
        """The robot's clock (s), cheaply: what the bridge's loop paces its ticks by."""
        return self.read().time

    @abstractmethod
    def command(self, q: np.ndarray, dq: np.ndarray) -> None:
        """The target the robot's joint impedance loop tracks from now on."""

    @abstractmethod
    def gripper(self, width: float, speed: float, max_force: float) -> None:
        """Start moving the fingers towards `width` (a grasp when closing: never squeezing harder than
        `max_force`); returns at once. Requests that come while one runs: the newest runs next."""

    @abstractmethod
    def control_success_rate(self) -> float | None:
        """libfranka's share of control packets that arrived in time over the last cycles (None: unknown)."""

    @abstractmethod
    def recover(self) -> None:
        """Clear the robot's reflexes and restart the impedance loop holding where it is."""

    @abstractmethod
    def stop(self) -> None:
        """Stop the arm gracefully and release the connection. Safe to call more than once."""
