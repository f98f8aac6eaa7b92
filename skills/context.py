"""Everything a skill may use, and the only way it reaches the robot: the measured and the commanded
state, goals for the controller and the trajectories' status, camera frames and perception, kinematics,
the planners, the recorder, the task's shared state (`task`) and the episode's random generator.
Motions composed from these are in skills/motion.py.

Simulator ground truth is `truth`, and only in the view of an implementation that declares it uses it
(`Skill.uses_truth`, `for_skill`); everyone else gets None, as on hardware."""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any, Callable, Generator

import numpy as np

from hw.backend import GroundTruth
from hw.types import ArmState, Frame
from skills.task_state import TaskState

if TYPE_CHECKING:
    from perception.observation import Observation
    from runtime.config.schema import RobotConfig
    from runtime.controller import Controller
    from runtime.kinematics import Kinematics
    from runtime.recorder import Recorder
    from skills.base import Skill
    from models.planner import Policy

Wait = Generator[None, None, bool]


@dataclass
class SkillContext:
    cfg: "RobotConfig"
    controller: "Controller"  # the context's own: skills use the methods below
    kinematics: "Kinematics"
    recorder: "Recorder"
    rng: np.random.Generator
    truth: GroundTruth | None = None
    task: TaskState = field(default_factory=TaskState)
    attempt: int = 0  # 0 on the first try of a state, 1.. on its retries
    services: Any = None  # a runtime.services_link.Services: perception and policies, in-process or over Zenoh

    def for_skill(self, skill_cls: type["Skill"], attempt: int) -> "SkillContext":
        """The view one skill instance gets: this context's state, config and connections, its
        attempt, and the ground truth only if the implementation declares it uses it."""
        return replace(self, attempt=attempt, truth=self.truth if skill_cls.uses_truth else None)

    @property
    def arms(self) -> tuple[str, str]:
        return self.cfg.arm_names

    @property
    def period_s(self) -> float:
        """The control period: one `yield` of a skill."""
        return self.controller.dt

    def time(self) -> float:
        """The robot's clock (s) at the last read."""
        return self.controller.now

    # --- the robot's state -----------------------------------------------------------------------
    def state(self, arm: str) -> ArmState:
        return self.controller.measured[arm]

    def tcp_pose(self, arm: str) -> np.ndarray:
        return self.kinematics.tcp_pose(arm, self.state(arm).q)

    def external_torque(self, arm: str) -> np.ndarray:
        """The joints' external torque estimate (N m), zeros where the backend gives none."""
        tau = self.state(arm).tau_ext
        return np.zeros(7) if tau is None else np.asarray(tau, dtype=float)

    def commanded_q(self, arm: str) -> np.ndarray:
        """The joint set point the controller sends now (where the trajectory is, not its goal)."""
        return self.controller.traj[arm].q

    # --- goals and the trajectories' status ------------------------------------------------------
    def set_goal(self, arm: str, q: np.ndarray, speed: float = 1.0, accel: float | None = None) -> bool:
        """Hand the controller a joint goal (`speed`, `accel`: fractions of the velocity and acceleration
        limits, runtime/trajectory.py); False if it lies outside the joint range or the arms are halted."""
        return self.controller.move_to(arm, q, speed, accel)

    def set_gripper(self, arm: str, width_m: float, force_n: float | None = None) -> None:
        self.controller.set_gripper(arm, width_m, force_n)

    def trajectory_done(self, arm: str) -> bool:
        """The arm's trajectory has reached its goal (the arm itself may lag behind)."""
        return self.controller.traj[arm].finished

    def arrived(self, arm: str, tol: float = 2e-3) -> bool:
        """Trajectory done and the measured joints within `tol` rad of the goal."""
        return self.controller.arrived(arm, tol)

    def wait(self, seconds: float, until: Callable[[], bool] | None = None) -> Wait:
        """Wait for `seconds` of robot time, or until `until()` is true (then True)."""
        end = self.time() + seconds
        while self.time() < end:
            if until is not None and until():
                return True
            yield
        return until is not None and until()

    # --- kinematics ------------------------------------------------------------------------------
    def solve_ik(self, arm: str, X_WG: np.ndarray, q_seed: np.ndarray | None = None,
                 position_tol_m: float | None = None, orientation_tol_rad: float | None = None) -> np.ndarray | None:
        """Joint positions that put the TCP at `X_WG` (seeded from `q_seed`, default the measured joints),
        within the config's IK tolerances unless given; None if none is found."""
        c = self.cfg.controller
        seed = self.state(arm).q if q_seed is None else q_seed
        return self.kinematics.solve_ik(
            arm, X_WG, seed, c.ik_position_tol_m if position_tol_m is None else position_tol_m,
            np.radians(c.ik_orientation_tol_deg) if orientation_tol_rad is None else orientation_tol_rad)

    # --- seeing and planning ---------------------------------------------------------------------
    def camera_frame(self, camera: str | None = None) -> Frame:
        """A new frame from `camera` (default: the first one), logged to the recording."""
        frame = self.controller.frame(camera or self.cfg.scene.cameras[0].name)
        self.recorder.image(frame)
        return frame

    def observe(self, frame: Frame | None = None) -> "Observation":
        """Per-part clouds of `frame` (default: a new one from the first camera), in-process or through the
        perception service, as `services.launch` says."""
        return self.services.observe(self.camera_frame() if frame is None else frame)

    def policy(self, name: str) -> "Policy":
        """A planner by name ('heuristic', 'service', 'learned', or 'package.module:Class')."""
        return self.services.policy(name)

    def log(self, text: str, level: str = "INFO") -> None:
        self.recorder.event(text, level)
