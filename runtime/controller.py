"""The fixed-rate controller: each tick it reads both arms, advances each arm's ruckig trajectory one
period towards its goal, and sends the resulting set points. Skills only set goals; nothing reaches the
backend without passing through here."""
from __future__ import annotations

import numpy as np

from hw.backend import Backend
from hw.types import ArmState, GripperCommand, JointCommand
from runtime.config.schema import RobotConfig
from runtime.trajectory import JointTrajectory


class Controller:
    def __init__(self, backend: Backend, cfg: RobotConfig):
        self.backend = backend
        self.arms = cfg.arm_names
        self.dt = 1.0 / cfg.controller.rate_hz
        self.gripper_force_max = cfg.controller.gripper.max_force_n
        self.measured: dict[str, ArmState] = {a: backend.read(a) for a in self.arms}
        self.traj = {a: JointTrajectory(self.dt, cfg.limits, self.measured[a].q) for a in self.arms}
        self.gripper_cmd = {a: GripperCommand(self.measured[a].gripper_width, self.gripper_force_max) for a in self.arms}
        self.ticks = 0
        self.halted = False  # a fault stopped the arms; goals are refused from then on

    # --- goals (what skills set) -------------------------------------------------------------
    def move_to(self, arm: str, q: np.ndarray, speed: float = 1.0, accel: float | None = None) -> bool:
        if self.halted:
            return False
        return self.traj[arm].move_to(q, speed, accel)

    def set_gripper(self, arm: str, width: float, max_force: float | None = None) -> None:
        if self.halted:
            return
        force = self.gripper_force_max if max_force is None else min(max_force, self.gripper_force_max)
        self.gripper_cmd[arm] = GripperCommand(float(np.clip(width, 0.0, 0.08)), float(force))
        self.backend.gripper(arm, self.gripper_cmd[arm])

    def halt(self) -> None:
        """Bring both arms to rest within the limits and refuse further goals (faults, Ctrl-C)."""
        self.halted = True
        for a in self.arms:
            self.traj[a].hold()

    def arrived(self, arm: str, tol: float = 2e-3) -> bool:
        t = self.traj[arm]
        return t.finished and float(np.max(np.abs(self.measured[arm].q - t.target))) < tol

    # --- the loop body ---------------------------------------------------------------------------
    def update(self) -> None:
        """Advance every trajectory one period and send the set points."""
        for a in self.arms:
            t = self.traj[a]
            t.step()
            self.backend.command(a, JointCommand(t.q, t.dq))

    def read(self) -> None:
        for a in self.arms:
            self.measured[a] = self.backend.read(a)
        self.ticks += 1
