"""The interface every planner behind the skills implements: heuristic, oracle, learned, or a client of
the inference service. One call turns what the robot saw into an AssemblyPlan. It lives below the skills,
with the models, because the learned policy and the inference service implement and serve it."""
from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from models.plan import AssemblyPlan, GraspPose
from perception.observation import Observation


class Policy(ABC):
    name: str = ""

    @abstractmethod
    def plan(self, obs: Observation, arms: tuple[str, str], rng: np.random.Generator) -> AssemblyPlan:
        """Grasps for `arms` (arms[0] takes the first part of `obs.parts`, arms[1] the second), the
        disassembly direction and the alignment transformation. Raise `PlanningError` when no plan exists."""

    def regrasp(self, obs: Observation, plan: AssemblyPlan, arm: str, part: str,
                rng: np.random.Generator) -> list[GraspPose] | None:
        """New grasp candidates for `arm` on `part` where it lies now (`obs`; `obs.poses` where known), the
        plan's direction and alignment kept: the other arm already holds its piece, and this one was
        nudged or toppled by a failed grasp. None: this policy cannot, and the skill carries the old
        candidates with the piece's measured motion. Raise `PlanningError` when none exists."""
        return None


class PlanningError(RuntimeError):
    """The policy found no acceptable plan for this observation (a failure outcome, not a crash)."""
