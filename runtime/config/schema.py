"""The `robot.yaml` schema: the aggregate of the components' own config types (the robot's in `hw.config`,
the simulator's in `hw.sim.config`, the services' in `runtime.services.config`), plus what only the
runtime reads: the controller's IK tolerances, the task and the recording. Every model forbids unknown
keys; ranges are checked where each type is defined, so that a run never starts with a value the robot
could not honour."""
from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, Field, field_validator

from hw.config import ArmConfig, ArmControlConfig, LimitsConfig, Strict, unique_names
from hw.franka.config import FrankaConfig
from hw.sim.config import SceneConfig, SimConfig
from runtime.services.config import ServicesConfig


class ControllerConfig(ArmControlConfig):
    """The `controller:` section: the robot's joint-loop settings (rate, gains, watchdog, gripper; the
    backend takes these), the tolerances of the runtime's own IK and the loop's clock, in one flat
    section."""

    ik_position_tol_m: Annotated[float, Field(gt=0.0, le=0.01)] = 1e-3
    ik_orientation_tol_deg: Annotated[float, Field(gt=0.0, le=10.0)] = 1.0
    # Whose clock the control loop keeps. `lockstep` (sim only): the plant waits while a skill computes,
    # so one seed gives one episode, bit for bit; the loop still checks signals, services and timeouts
    # every period of wall time. `realtime`: ticks follow the wall clock and the arms hold (or follow
    # their trajectory) while a skill computes: what real arms need, also runnable on the sim.
    # `auto`: lockstep on the sim, realtime on real arms (RobotConfig.clock resolves it).
    clock: Literal["auto", "lockstep", "realtime"] = "auto"


class BackendConfig(Strict):
    kind: Literal["sim", "franka"] = "sim"
    sim: SimConfig = SimConfig()
    franka: FrankaConfig = FrankaConfig()  # real Pandas behind one bridge per arm (hw/franka)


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
    # When the task counts as succeeded: `done` (the state machine reached `done`), or reaching `done` with
    # the object assembled by the paper's metric (`assembled_paper`) or strictly (`assembled_strict`;
    # runtime/assembly_metrics.py). A run whose criterion does not hold is `failed`, whatever its skills said.
    success: Literal["done", "assembled_paper", "assembled_strict"] = "done"
    max_sim_time_s: Annotated[float, Field(gt=0.0)] = 120.0
    # Wall-clock seconds one computation of a skill (between two ticks) may take under the lockstep clock
    # before it is cancelled and its state times out. In lockstep the robot's clock stands still while a
    # skill computes, so a state's own timeout_s (robot time) cannot end a hung computation, and tying it
    # to the wall clock would make the episode depend on the machine's speed. Under the realtime clock a
    # state's timeout_s counts its computations too.
    compute_timeout_s: Annotated[float, Field(gt=0.0)] = 180.0


class RecordingConfig(Strict):
    enabled: bool = True
    out_dir: str = "runs"
    application_id: str = "biassemble"
    camera_hz: Annotated[float, Field(gt=0.0, le=60.0)] = 0.5  # plus every frame perception takes
    # The recording's own camera images (at camera_hz): colour only, at this fraction of the camera's
    # resolution; the frames perception takes are recorded whole (colour, depth, labels).
    camera_scale: Annotated[float, Field(gt=0.0, le=1.0)] = 0.5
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
        return unique_names(arms, "arm")

    @property
    def clock(self) -> str:
        """The control loop's clock, `controller.clock` with `auto` resolved: lockstep on the sim,
        realtime on real arms."""
        if self.controller.clock != "auto":
            return self.controller.clock
        return "lockstep" if self.backend.kind == "sim" else "realtime"

    @property
    def loop_priority(self) -> int | None:
        """The SCHED_FIFO priority of the control loop's thread under the realtime clock:
        `controller.realtime_priority`, except beside a sim twin that this run launches on its own cores,
        where the loop stays time-shared: a real-time loop there took CPU from the twin's plant and
        bridges (benchmarks/bridge.py: command age at the bridge p99 16-34 ms against 10-14 ms)."""
        if self.backend.kind == "franka" and self.backend.franka.launch == "twin":
            return None
        return self.controller.realtime_priority

    @property
    def arm_names(self) -> tuple[str, str]:
        return (self.arms[0].name, self.arms[1].name)

    def arm(self, name: str) -> ArmConfig:
        return next(a for a in self.arms if a.name == name)
