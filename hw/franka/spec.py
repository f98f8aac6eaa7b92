"""What a bridge process is built from: the robot-level sections of robot.yaml (and, for the sim twin,
the simulator's), as one model that travels to a child process as JSON."""
from __future__ import annotations

from typing import Any

import numpy as np

from hw.config import ArmConfig, ArmControlConfig, LimitsConfig, Strict
from hw.franka.config import FrankaConfig
from hw.franka.watchdog import Guards
from hw.panda import limits as panda
from hw.sim.config import SceneConfig, SimConfig


class BridgeSpec(Strict):
    arms: list[ArmConfig]
    control: ArmControlConfig
    limits: LimitsConfig
    franka: FrankaConfig
    # The sim twin's plant (unused by real bridges).
    sim: SimConfig = SimConfig()
    scene: SceneConfig = SceneConfig()
    seed: int = 0

    @classmethod
    def of(cls, cfg: Any) -> BridgeSpec:
        """From the runtime's validated `RobotConfig` (its controller section less the runtime's own keys)."""
        control = ArmControlConfig.model_validate(cfg.controller.model_dump(include=set(ArmControlConfig.model_fields)))
        return cls(arms=list(cfg.arms), control=control, limits=cfg.limits, franka=cfg.backend.franka,
                   sim=cfg.backend.sim, scene=cfg.scene, seed=cfg.seed)

    @property
    def arm_names(self) -> tuple[str, ...]:
        return tuple(arm.name for arm in self.arms)

    def index(self, arm: str) -> int:
        if arm not in self.arm_names:
            raise KeyError(f"unknown arm '{arm}' (the config has {list(self.arm_names)})")
        return self.arm_names.index(arm)

    def endpoint(self, arm: str) -> str:
        return self.franka.endpoint(arm, self.index(arm))

    def guards(self) -> Guards:
        """The watchdog's bounds: the Panda's whole joint range (the runtime keeps its targets inside the
        configured margin, and a halt may brake a little past a target), the configured velocity limit."""
        return Guards(q_min=panda.Q_MIN.copy(), q_max=panda.Q_MAX.copy(), dq_max=np.asarray(self.limits.velocity),
                      max_jump_rad=self.franka.max_jump_rad, command_timeout_s=self.control.command_timeout_s)
