"""The skill interface.

A skill is one phase of a task (move, pick, align, ...). The state machine builds it with its validated
parameters and a `SkillContext`, then drives `run()`, a generator:

- each `yield` hands one control tick back to the runtime (the controller advances the trajectories,
  the backend steps, the recorder logs) and resumes the skill on the next tick;
- `value = yield Until(ready)` hands ticks back until `ready()` returns something truthy, which becomes
  `value`: the runtime asks `ready()` on the control thread at every tick, at the moment it would have
  resumed the skill, so waiting for a motion costs no hand-off to the skill's thread (runtime/skill_worker.py);
- `return Result(...)` ends the skill with an outcome and a reason;
- if the state times out or the episode stops, the runtime closes the generator (`GeneratorExit` is
  raised at the current `yield`) and then calls `abort()`.

Implementations declare their parameters as a pydantic model `Params`, so `robot.yaml` is checked
before anything moves, and may override `check_params` to cross-check them against the whole config
(arm names, for example). An implementation that reads the simulator's ground truth says so
(`uses_truth = True`): only it gets `ctx.truth`, and a config that selects it on a backend without
truth is refused."""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from enum import Enum
from typing import TYPE_CHECKING, Annotated, Any, ClassVar, Generator

from pydantic import BaseModel, ConfigDict, Field

from hw.panda import limits as panda
from skills.until import Until

if TYPE_CHECKING:
    from skills.context import SkillContext


class Outcome(str, Enum):
    SUCCEEDED = "succeeded"
    FAILED = "failed"
    TIMED_OUT = "timed_out"


@dataclass(frozen=True)
class Result:
    outcome: Outcome
    reason: str = ""

    @staticmethod
    def ok(reason: str = "") -> "Result":
        return Result(Outcome.SUCCEEDED, reason)

    @staticmethod
    def fail(reason: str) -> "Result":
        return Result(Outcome.FAILED, reason)


Run = Generator[Until | None, Any, Result]


class GripperForceLimit:
    """Marks a parameter that becomes a gripper command's force: the config loader checks it against
    `controller.gripper.max_force_n`, which caps every gripper command (runtime/config/sections.py)."""


# A force (N) a skill commands the gripper to squeeze with.
GripperForceN = Annotated[float, Field(gt=0.0, le=panda.GRIPPER_FORCE_MAX), GripperForceLimit]


class SkillParams(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Skill(ABC):
    skill: ClassVar[str]  # the skill this implements: "move", "pick", ...
    impl: ClassVar[str]  # the implementation's registry name: "default", "heuristic", ...
    Params: ClassVar[type[SkillParams]] = SkillParams
    uses_truth: ClassVar[bool] = False  # reads the simulator's ground truth (`ctx.truth`): an oracle

    def __init__(self, params: Any, ctx: "SkillContext"):
        self.params = params
        self.ctx = ctx

    @classmethod
    def check_params(cls, params: Any, cfg: Any) -> Any:
        """Return the params (possibly normalised), or a string saying what is wrong. `cfg`: the whole
        config (the runtime's RobotConfig)."""
        return params

    @abstractmethod
    def run(self) -> Run:
        """The skill's body: yield once per control tick, return a Result."""

    def abort(self) -> None:
        """Called after the generator was closed early (timeout, fault, Ctrl-C). Default: nothing; the
        runtime itself brings the arms to rest."""
