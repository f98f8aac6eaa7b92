"""The robot-level settings every backend takes: where the arms stand and start, how their joint loop
follows set points (rate, impedance gains, watchdog, gripper), and the kinematic limits every commanded
motion respects. Every model forbids unknown keys; ranges are the Panda's datasheet, so that a run never
starts with a value the robot could not honour."""
from __future__ import annotations

from typing import Annotated

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator

from hw.panda import limits as panda

Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
Vec7 = Annotated[list[float], Field(min_length=7, max_length=7)]
Name = Annotated[str, Field(pattern=r"^[a-z][a-z0-9_]*$")]


def unique_names(items: list, what: str) -> list:
    names = [item.name for item in items]
    if len(set(names)) != len(names):
        raise ValueError(f"{what} names must be unique (got {names})")
    return items


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)


class Pose(Strict):
    """A pose as position (m) and roll-pitch-yaw (degrees, fixed axes X then Y then Z)."""

    xyz: Vec3 = [0.0, 0.0, 0.0]
    rpy_deg: Vec3 = [0.0, 0.0, 0.0]

    def matrix(self) -> np.ndarray:
        from pydrake.math import RigidTransform, RollPitchYaw

        return RigidTransform(RollPitchYaw(np.radians(self.rpy_deg)), self.xyz).GetAsMatrix4()


def _check_joint_range(q: list[float], what: str) -> list[float]:
    for i, (v, lo, hi) in enumerate(zip(q, panda.Q_MIN, panda.Q_MAX)):
        if not lo <= v <= hi:
            raise ValueError(f"{what}: joint {i + 1} = {v:.4f} rad is outside the Panda's range [{lo}, {hi}]")
    return q


class ArmConfig(Strict):
    name: Name
    base: Pose
    q0: Vec7 = list(panda.Q_READY)
    gripper_width0: Annotated[float, Field(ge=0.0, le=panda.GRIPPER_WIDTH_MAX)] = panda.GRIPPER_WIDTH_MAX

    @field_validator("q0")
    @classmethod
    def _q0_in_range(cls, q: list[float]) -> list[float]:
        return _check_joint_range(q, "initial joint positions")


def _bounded(values: list[float], bound: np.ndarray, what: str) -> list[float]:
    for i, (v, b) in enumerate(zip(values, bound)):
        if not 0 < v <= b:
            raise ValueError(f"{what} of joint {i + 1} = {v} must be in (0, {b}] (Panda datasheet)")
    return values


class LimitsConfig(Strict):
    """Kinematic limits every commanded motion respects. Defaults are the Panda datasheet; values may be
    lowered (a slower, gentler robot), never raised."""

    velocity: Vec7 = list(panda.DQ_MAX)
    acceleration: Vec7 = list(panda.DDQ_MAX)
    jerk: Vec7 = list(panda.DDDQ_MAX)
    # Commanded joint positions (goals, IK solutions) stay this far inside the datasheet range, so that
    # tracking overshoot does not trip a real Panda's joint-limit reflex.
    position_margin_rad: Annotated[float, Field(ge=0.05, le=0.2)] = 0.05

    @field_validator("velocity")
    @classmethod
    def _v(cls, v: list[float]) -> list[float]:
        return _bounded(v, panda.DQ_MAX, "velocity limit")

    @field_validator("acceleration")
    @classmethod
    def _a(cls, v: list[float]) -> list[float]:
        return _bounded(v, panda.DDQ_MAX, "acceleration limit")

    @field_validator("jerk")
    @classmethod
    def _j(cls, v: list[float]) -> list[float]:
        return _bounded(v, panda.DDDQ_MAX, "jerk limit")

    def q_min(self) -> np.ndarray:
        return panda.Q_MIN + self.position_margin_rad

    def q_max(self) -> np.ndarray:
        return panda.Q_MAX - self.position_margin_rad


class GripperConfig(Strict):
    max_force_n: Annotated[float, Field(gt=0.0, le=panda.GRIPPER_FORCE_MAX)] = 70.0
    speed_mps: Annotated[float, Field(gt=0.0, le=panda.GRIPPER_SPEED_MAX)] = 0.1


class ArmControlConfig(Strict):
    """How the robot's own joint loop follows the set points it is sent: the rate they come at (one per
    control tick), its impedance gains, how old a set point may get, and the gripper."""

    rate_hz: Annotated[float, Field(gt=0.0, le=1000.0)] = 500.0
    # Joint impedance gains of the robot's own joint-level loop (libfranka's example gains).
    kp: Vec7 = [600.0, 600.0, 600.0, 600.0, 250.0, 150.0, 50.0]
    kd: Vec7 = [50.0, 50.0, 50.0, 50.0, 30.0, 25.0, 15.0]
    # A set point older than this is stale: the backend holds the arm where it is.
    command_timeout_s: Annotated[float, Field(gt=0.0, le=1.0)] = 0.05
    gripper: GripperConfig = GripperConfig()
    # The thread that keeps the period (the runtime's loop under the realtime clock, a robot bridge's loop) runs
    # SCHED_FIFO at this priority (Linux, 1-99; as libfranka's own loop), so neither a skill's computation nor
    # another busy process delays a tick; below an RT kernel's interrupt threads (50). null: time-shared.
    # Where the OS refuses it, the process warns and goes on time-shared (hw/realtime_priority.py).
    realtime_priority: Annotated[int, Field(ge=1, le=99)] | None = 40

    @field_validator("kp", "kd")
    @classmethod
    def _non_negative(cls, v: list[float]) -> list[float]:
        if any(g < 0 for g in v):
            raise ValueError("gains must be >= 0")
        return v
