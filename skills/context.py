"""Everything a skill may use, and the only way it reaches the robot: the measured and the commanded
state, goals and the trajectories' status, camera frames and perception, kinematics, the planners, the
recorder, the task's shared state (`task`) and the episode's random generator. Motions composed from
these are in skills/motion.py; the runtime parts it wraps are typed in skills/ports.py.

Simulator ground truth is `truth`, and only in the view of an implementation that declares it uses it
(`Skill.uses_truth`, `for_skill`); everyone else gets None, as on hardware."""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any, Callable, Generator

import numpy as np

from hw.backend import GroundTruth
from hw.types import ArmState, Frame
from skills.until import Until
from skills.ports import IkTolerance, Kinematics, Recorder, Robot
from skills.task_state import TaskState

if TYPE_CHECKING:
    from models.planner import Policy
    from perception.observation import Observation

Wait = Generator[None, None, bool]


@dataclass
class SkillContext:
    cfg: Any  # the whole validated config (the runtime's RobotConfig)
    robot: Robot  # the context's own: skills use the methods below
    kinematics: Kinematics
    recorder: Recorder
    rng: np.random.Generator
    ik_tolerance: IkTolerance  # the config's (controller.ik_*), unless a call asks for its own
    truth: GroundTruth | None = None
    task: TaskState = field(default_factory=TaskState)
    attempt: int = 0  # 0 on the first try of a state, 1.. on its retries
    services: Any = None  # a runtime.services_link.Services: perception and policies, in-process or over Zenoh

    def for_skill(self, skill_cls: type, attempt: int) -> "SkillContext":
        """The view one skill instance gets: this context's state, config and connections, its
        attempt, and the ground truth only if the implementation (a `Skill` subclass) declares it uses
        it (`uses_truth`)."""
        return replace(self, attempt=attempt, truth=self.truth if skill_cls.uses_truth else None)

    @property
    def arms(self) -> tuple[str, str]:
        return self.cfg.arm_names

    @property
    def period_s(self) -> float:
        """The control period: one `yield` of a skill."""
        return self.robot.dt

    def time(self) -> float:
        """The robot's clock (s) at the last read."""
        return self.robot.now

    # --- the robot's state -----------------------------------------------------------------------
    def state(self, arm: str) -> ArmState:
        return self.robot.measured[arm]

    def tcp_pose(self, arm: str) -> np.ndarray:
        return self.kinematics.tcp_pose(arm, self.state(arm).q)

    def external_torque(self, arm: str) -> np.ndarray:
        """The joints' external torque estimate (N m), zeros where the backend gives none."""
        tau = self.state(arm).tau_ext
        return np.zeros(7) if tau is None else np.asarray(tau, dtype=float)

    def commanded_q(self, arm: str) -> np.ndarray:
        """The joint set point sent now (where the trajectory is, not its goal)."""
        return self.robot.traj[arm].q

    # --- goals and the trajectories' status ------------------------------------------------------
    def set_goal(self, arm: str, q: np.ndarray, speed: float = 1.0, accel: float | None = None) -> bool:
        """Set a joint goal (`speed`, `accel`: fractions of the velocity and acceleration
        limits, runtime/trajectory.py); False if it lies outside the joint range or the arms are halted."""
        return self.robot.move_to(arm, q, speed, accel)

    def set_gripper(self, arm: str, width_m: float, force_n: float | None = None) -> None:
        self.robot.set_gripper(arm, width_m, force_n)

    def trajectory_done(self, arm: str) -> bool:
        """The arm's trajectory has reached its goal (the arm itself may lag behind)."""
        return self.robot.traj[arm].finished

    def arrived(self, arm: str, tol: float = 2e-3) -> bool:
        """Trajectory done and the measured joints within `tol` rad of the goal."""
        return self.robot.arrived(arm, tol)

    def wait(self, seconds: float, until: Callable[[], bool] | None = None) -> Wait:
        """Wait for `seconds` of robot time, or until `until()` is true (then True)."""
        end = self.time() + seconds

        def over() -> tuple[bool] | None:
            """(True,) once `until()` holds; (whether it holds,) when the time is up."""
            if self.time() < end:
                return (True,) if until is not None and until() else None
            return (until is not None and bool(until()),)

        outcome = over() or (yield Until(over))
        return outcome[0]

    # --- kinematics ------------------------------------------------------------------------------
    def solve_ik(self, arm: str, X_WG: np.ndarray, q_seed: np.ndarray | None = None,
                 tolerance: IkTolerance | None = None) -> np.ndarray | None:
        """Joint positions that put the TCP at `X_WG` (seeded from `q_seed`, default the measured joints),
        within `tolerance` (default the config's); None if none is found."""
        tol = self.ik_tolerance if tolerance is None else tolerance
        seed = self.state(arm).q if q_seed is None else q_seed
        return self.kinematics.solve_ik(arm, X_WG, seed, tol.position_m, tol.orientation_rad)

    # --- seeing and planning ---------------------------------------------------------------------
    def camera_frame(self, camera: str | None = None) -> Frame:
        """A new frame from `camera` (default: the first one), logged to the recording."""
        frame = self.robot.frame(camera or self.cfg.scene.cameras[0].name)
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
