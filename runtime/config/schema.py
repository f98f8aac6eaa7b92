"""The `robot.yaml` schema. Every model forbids unknown keys; ranges are checked here so that a run never
starts with a value the robot could not honour."""
from __future__ import annotations

from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from hw.panda import limits as panda
from objects.spec import ObjectSpec
from runtime.services.config import ServicesConfig

Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
Vec7 = Annotated[list[float], Field(min_length=7, max_length=7)]
PositiveFloat = Annotated[float, Field(gt=0)]


def _unique_names(items: list, what: str) -> list:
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
    name: Annotated[str, Field(pattern=r"^[a-z][a-z0-9_]*$")]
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
    position_margin_rad: Annotated[float, Field(ge=0.0, le=0.2)] = 0.01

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


class ControllerConfig(Strict):
    rate_hz: Annotated[float, Field(gt=0.0, le=1000.0)] = 500.0
    # Joint impedance gains of the robot's own joint-level loop (libfranka's example gains).
    kp: Vec7 = [600.0, 600.0, 600.0, 600.0, 250.0, 150.0, 50.0]
    kd: Vec7 = [50.0, 50.0, 50.0, 50.0, 30.0, 25.0, 15.0]
    # A set point older than this is stale: the backend holds the arm where it is.
    command_timeout_s: Annotated[float, Field(gt=0.0, le=1.0)] = 0.05
    gripper: GripperConfig = GripperConfig()
    ik_position_tol_m: Annotated[float, Field(gt=0.0, le=0.01)] = 1e-3
    ik_orientation_tol_deg: Annotated[float, Field(gt=0.0, le=10.0)] = 1.0
    # Whose clock the control loop keeps. `lockstep` (sim only): the plant waits while a skill computes,
    # so one seed gives one episode, bit for bit; the loop still checks signals, services and timeouts
    # every period of wall time. `realtime`: ticks follow the wall clock and the arms hold (or follow
    # their trajectory) while a skill computes: what real arms need, also runnable on the sim.
    # `auto`: lockstep on the sim, realtime on real arms (RobotConfig.clock resolves it).
    clock: Literal["auto", "lockstep", "realtime"] = "auto"

    @field_validator("kp", "kd")
    @classmethod
    def _non_negative(cls, v: list[float]) -> list[float]:
        if any(g < 0 for g in v):
            raise ValueError("gains must be >= 0")
        return v


class SimConfig(Strict):
    time_step: Annotated[float, Field(gt=0.0, le=0.01)] = 2e-3
    contact_approximation: Literal["lagged", "sap", "similar"] = "lagged"
    # 0 = as fast as possible; 1 = wall-clock paced.
    realtime_rate: Annotated[float, Field(ge=0.0)] = 0.0


class FrankaConfig(Strict):
    """Connection settings for real Pandas (the `franka` backend; not implemented yet)."""

    hosts: dict[str, str]  # arm name -> robot IP


class BackendConfig(Strict):
    kind: Literal["sim", "franka"] = "sim"
    sim: SimConfig = SimConfig()
    franka: FrankaConfig | None = None

    @model_validator(mode="after")
    def _franka_needs_hosts(self) -> "BackendConfig":
        if self.kind == "franka" and self.franka is None:
            raise ValueError("backend.kind is 'franka' but no backend.franka section gives the robots' hosts")
        return self


class CameraConfig(Strict):
    name: Annotated[str, Field(pattern=r"^[a-z][a-z0-9_]*$")] = "overhead"
    position: Vec3 = [0.0, -0.55, 1.25]
    look_at: Vec3 = [0.0, 0.0, 0.42]
    width: Annotated[int, Field(ge=16, le=4096)] = 448
    height: Annotated[int, Field(ge=16, le=4096)] = 448
    fov_y_deg: Annotated[float, Field(gt=1.0, lt=170.0)] = 55.0
    depth_range_m: Annotated[list[float], Field(min_length=2, max_length=2)] = [0.1, 3.0]

    @field_validator("depth_range_m")
    @classmethod
    def _range(cls, v: list[float]) -> list[float]:
        if not 0 < v[0] < v[1]:
            raise ValueError(f"depth range must satisfy 0 < near < far (got {v})")
        return v


class TableConfig(Strict):
    size: Vec3 = [0.8, 1.6, 0.04]  # m; the table's top is at z = top_z
    center_xy: Annotated[list[float], Field(min_length=2, max_length=2)] = [0.0, 0.0]
    top_z: Annotated[float, Field(ge=0.0, le=1.5)] = 0.0

    @field_validator("size")
    @classmethod
    def _size(cls, v: list[float]) -> list[float]:
        if any(s <= 0 for s in v):
            raise ValueError("table size must be positive")
        return v


class SceneConfig(Strict):
    table: TableConfig = TableConfig()
    friction: Annotated[float, Field(gt=0.0, le=2.0)] = 1.0
    cameras: list[CameraConfig] = [CameraConfig()]
    object: ObjectSpec | None = None  # the fractured object on the table; None = an empty table
    placement_seed: int = 0

    @field_validator("cameras")
    @classmethod
    def _unique(cls, v: list[CameraConfig]) -> list[CameraConfig]:
        return _unique_names(v, "camera")


Outcome = Literal["succeeded", "failed", "timed_out"]
TERMINALS = ("done", "fail")


class StateConfig(Strict):
    """One state of the task: a skill, its implementation, its parameters, and where each outcome leads."""

    skill: str
    impl: str = "default"
    params: Any = {}  # a mapping here; the skill implementation's own `Params` model after loading
    timeout_s: Annotated[float, Field(gt=0.0, le=600.0)] = 30.0
    retries: Annotated[int, Field(ge=0, le=20)] = 0
    transitions: dict[Outcome, str] = {"succeeded": "done", "failed": "fail", "timed_out": "fail"}


    @field_validator("params")
    @classmethod
    def _mapping(cls, v: Any) -> Any:
        if not isinstance(v, (dict, BaseModel)):
            raise ValueError(f"params must be a mapping of the skill's parameters (got {type(v).__name__})")
        return v


class TaskConfig(Strict):
    initial: str
    states: dict[str, StateConfig]
    max_sim_time_s: Annotated[float, Field(gt=0.0)] = 120.0


class RecordingConfig(Strict):
    enabled: bool = True
    out_dir: str = "runs"
    application_id: str = "biassemble"
    camera_hz: Annotated[float, Field(gt=0.0, le=60.0)] = 0.5  # plus every frame perception takes
    scene_hz: Annotated[float, Field(gt=0.0, le=1000.0)] = 50.0


class RobotConfig(Strict):
    seed: int = 0
    backend: BackendConfig = BackendConfig()
    arms: Annotated[list[ArmConfig], Field(min_length=2, max_length=2)]
    controller: ControllerConfig = ControllerConfig()
    limits: LimitsConfig = LimitsConfig()
    scene: SceneConfig = SceneConfig()
    task: TaskConfig
    services: ServicesConfig = ServicesConfig()
    recording: RecordingConfig = RecordingConfig()

    @field_validator("arms")
    @classmethod
    def _arm_names(cls, arms: list[ArmConfig]) -> list[ArmConfig]:
        return _unique_names(arms, "arm")

    @property
    def clock(self) -> str:
        """The control loop's clock, `controller.clock` with `auto` resolved: lockstep on the sim,
        realtime on real arms."""
        if self.controller.clock != "auto":
            return self.controller.clock
        return "lockstep" if self.backend.kind == "sim" else "realtime"

    @property
    def arm_names(self) -> tuple[str, str]:
        return (self.arms[0].name, self.arms[1].name)

    def arm(self, name: str) -> ArmConfig:
        return next(a for a in self.arms if a.name == name)
