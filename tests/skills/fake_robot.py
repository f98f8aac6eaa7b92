"""A stand-in for the robot (the runtime's controller) a SkillContext wraps, for testing motions without a sim: each arm's
trajectory reaches its goal after `ticks_to_goal` ticks; an arm can be blocked at a joint position
(the trajectory finishes, the arm stays short of it)."""
from __future__ import annotations

from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np

from hw.types import ArmState
from runtime.recorder import Recorder
from skills.context import SkillContext
from skills.ports import IkTolerance
from skills.until import Until


@dataclass
class FakeTrajectory:
    q: np.ndarray
    target: np.ndarray
    ticks_left: int = 0

    @property
    def finished(self) -> bool:
        return self.ticks_left == 0


@dataclass
class FakeController:
    arms: tuple[str, ...] = ("left", "right")
    dt: float = 0.01
    ticks_to_goal: int = 5
    now: float = 0.0
    blocked_at: dict[str, np.ndarray] = field(default_factory=dict)  # arm -> where contact stops it
    goals: list[tuple[str, np.ndarray, float, float | None]] = field(default_factory=list)
    grippers: list[tuple[str, float, float | None]] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.measured = {a: ArmState(q=np.zeros(7), dq=np.zeros(7), gripper_width=0.08, gripper_speed=0.0) for a in self.arms}
        self.traj = {a: FakeTrajectory(np.zeros(7), np.zeros(7)) for a in self.arms}

    def move_to(self, arm: str, q: np.ndarray, speed: float = 1.0, accel: float | None = None) -> bool:
        self.goals.append((arm, np.asarray(q, dtype=float), speed, accel))
        self.traj[arm] = FakeTrajectory(self.traj[arm].q, np.asarray(q, dtype=float), self.ticks_to_goal)
        return True

    def set_gripper(self, arm: str, width: float, max_force: float | None = None) -> None:
        self.grippers.append((arm, width, max_force))

    def arrived(self, arm: str, tol: float = 2e-3) -> bool:
        t = self.traj[arm]
        return t.finished and float(np.max(np.abs(self.measured[arm].q - t.target))) < tol

    def tick(self) -> None:
        """One control period: trajectories advance, the arms follow (or stay blocked)."""
        self.now += self.dt
        for arm, t in self.traj.items():
            if t.ticks_left:
                t.ticks_left -= 1
                t.q = t.target if t.ticks_left == 0 else t.q + (t.target - t.q) / (t.ticks_left + 1)
            q = self.blocked_at.get(arm, t.q)
            self.measured[arm] = ArmState(q=np.array(q, dtype=float), dq=np.zeros(7), gripper_width=0.08, gripper_speed=0.0)


def fake_context(controller: FakeController, **fields) -> SkillContext:
    cfg = SimpleNamespace(arm_names=controller.arms, limits=SimpleNamespace(q_min=lambda: np.full(7, -3.0),
                                                                            q_max=lambda: np.full(7, 3.0)))
    return SkillContext(cfg=cfg, robot=controller, kinematics=None,
                        recorder=Recorder(None, "test", "test", controller.arms, []), rng=np.random.default_rng(0),
                        ik_tolerance=IkTolerance(1e-3, 0.01), **fields)


def drive(run, controller: FakeController, max_ticks: int = 1000):
    """Run a motion generator to its end as the runtime does (runtime/task.py): one controller tick per
    yield, and an `Until` asked once per tick until it holds, its value sent in; (its value, ticks taken)."""
    waiting, value = None, None
    for ticks in range(max_ticks):
        if waiting is not None:
            value = waiting.ready()
            if not value:
                controller.tick()
                continue
        try:
            yielded = run.send(value)
        except StopIteration as done:
            return done.value, ticks
        waiting, value = (yielded if isinstance(yielded, Until) else None), None
        controller.tick()
    raise AssertionError(f"the motion did not end within {max_ticks} ticks")
