"""The Zenoh keys of the robot bridges, under `backend.franka.prefix` (arm names never start with '_',
so the runtime's and the cameras' keys cannot collide with an arm's)."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class BridgeKeys:
    prefix: str

    def state(self, arm: str) -> str:
        """Published by the bridge every tick: the arm's `ArmReport`."""
        return f"{self.prefix}/{arm}/state"

    def setpoint(self, arm: str) -> str:
        """Published by the runtime every tick: a `Setpoint`."""
        return f"{self.prefix}/{arm}/setpoint"

    def gripper(self, arm: str) -> str:
        """Published by the runtime when a skill moves the fingers: a `GripperRequest`."""
        return f"{self.prefix}/{arm}/gripper"

    def recover(self, arm: str) -> str:
        """Query: clear the arm's faults after checking its mode (never done by the bridge itself)."""
        return f"{self.prefix}/{arm}/recover"

    def info(self, arm: str) -> str:
        """Query: driver, versions, robot mode and control success rate (the preflight reads it)."""
        return f"{self.prefix}/{arm}/info"

    def alive(self, arm: str) -> str:
        return f"{self.prefix}/{arm}/alive"

    @property
    def all_alive(self) -> str:
        return f"{self.prefix}/*/alive"

    @property
    def runtime_alive(self) -> str:
        """The runtime's liveliness token: without it every bridge holds its arm."""
        return f"{self.prefix}/_runtime/alive"

    def frame(self, camera: str) -> str:
        """Query (sim twin only): the camera's `Frame` as the twin renders it now."""
        return f"{self.prefix}/_camera/{camera}/frame"

    def arm_of(self, alive_key: str) -> str:
        """'biassemble/robot/left/alive' -> 'left' ('' for keys that are not an arm's)."""
        head, _, arm = alive_key.removesuffix("/alive").rpartition("/")
        return arm if head == self.prefix and not arm.startswith("_") else ""
