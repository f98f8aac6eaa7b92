"""What a skill may use: goals for the controller, the robot's measured state and kinematics, the
task's shared state (`blackboard`), the recorder, and motion helpers written as generators
(`yield from ctx.move_joints(...)`). Simulator ground truth is reachable only as `ctx.truth`, which
is None on hardware; only oracle implementations and the verdict may touch it."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Generator

import numpy as np

from hw.backend import GroundTruth
from hw.types import ArmState

if TYPE_CHECKING:
    from perception.observation import Observation
    from skills.policy import Policy
    from runtime.config.schema import RobotConfig
    from runtime.controller import Controller
    from runtime.kinematics import Kinematics
    from runtime.recorder import Recorder

Wait = Generator[None, None, bool]


@dataclass
class SkillContext:
    cfg: "RobotConfig"
    controller: "Controller"
    kinematics: "Kinematics"
    recorder: "Recorder"
    rng: np.random.Generator
    truth: GroundTruth | None = None
    blackboard: dict[str, Any] = field(default_factory=dict)
    attempt: int = 0  # 0 on the first try of a state, 1.. on its retries
    services: Any = None  # a runtime.perception_link.Services: perception and policies, in-process or over Zenoh

    @property
    def arms(self) -> tuple[str, str]:
        return self.cfg.arm_names

    def time(self) -> float:
        return self.controller.backend.time()

    def state(self, arm: str) -> ArmState:
        return self.controller.measured[arm]

    def tcp_pose(self, arm: str) -> np.ndarray:
        return self.kinematics.tcp_pose(arm, self.state(arm).q)

    def observe(self, camera: str | None = None) -> "Observation":
        """Take a camera frame and turn it into per-part clouds (in-process or through the perception
        service, as `services.launch` says). The frame is recorded too."""
        frame = self.controller.backend.frame(camera or self.cfg.scene.cameras[0].name)
        self.recorder.image(frame)
        return self.services.observe(frame)

    def policy(self, name: str) -> "Policy":
        """A planner by name ('heuristic', 'service', 'learned', or 'package.module:Class')."""
        return self.services.policy(name)

    def log(self, text: str, level: str = "INFO") -> None:
        self.recorder.event(text, level)

    # --- motions ---------------------------------------------------------------------------------
    def solve_ik(self, arm: str, X_WG: np.ndarray, q_seed: np.ndarray | None = None) -> np.ndarray | None:
        c = self.cfg.controller
        seed = self.state(arm).q if q_seed is None else q_seed
        return self.kinematics.solve_ik(arm, X_WG, seed, c.ik_position_tol_m, np.radians(c.ik_orientation_tol_deg))

    def move_joints(self, goals: dict[str, np.ndarray], speed: float = 1.0, tol: float = 2e-3,
                    accel: float | None = None) -> Wait:
        """Move the named arms to joint goals together (`speed`, `accel`: fractions of the velocity and
        acceleration limits, runtime/trajectory.py); True once all have arrived within `tol` rad.
        False at once if a goal lies outside the joint range."""
        ok = all([self.controller.move_to(arm, q, speed, accel) for arm, q in goals.items()])
        if not ok:
            return False
        while not all(self.controller.arrived(arm, tol) for arm in goals):
            yield
        return True

    def move_tcp(self, goals: dict[str, np.ndarray], speed: float = 1.0, tol: float = 2e-3) -> Generator[None, None, str]:
        """Move TCPs to world poses via IK; returns "" on arrival, else what went wrong."""
        joint_goals = {}
        for arm, X in goals.items():
            q = self.solve_ik(arm, X)
            if q is None:
                return f"no IK solution for {arm} TCP at {np.round(X[:3, 3], 3).tolist()}"
            joint_goals[arm] = q
        arrived = yield from self.move_joints(joint_goals, speed, tol)
        return "" if arrived else "joint goal outside the joint range"

    def gripper(self, goals: dict[str, tuple[float, float | None]], settle_s: float = 0.1,
                timeout_s: float = 3.0) -> Wait:
        """Command widths (m) with force limits (N) and wait until the fingers stop: each width changes by
        less than 0.2 mm over `settle_s` (reached the width, or squeezing an object). False on timeout."""
        for arm, (width, force) in goals.items():
            self.controller.set_gripper(arm, width, force)
        window = max(2, round(settle_s / self.controller.dt))
        history: list[list[float]] = []
        end = self.time() + timeout_s
        while self.time() < end:
            yield
            history.append([self.state(a).gripper_width for a in goals])
            if len(history) > window:
                history.pop(0)
                span = np.ptp(np.asarray(history), axis=0)
                if np.all(span < 2e-4):
                    return True
        return False

    def wait(self, seconds: float, until: Callable[[], bool] | None = None) -> Wait:
        """Wait for `seconds` of robot time, or until `until()` is true (then True)."""
        end = self.time() + seconds
        while self.time() < end:
            if until is not None and until():
                return True
            yield
        return until is not None and until()
