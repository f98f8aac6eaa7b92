"""The interface every planner behind the skills implements: heuristic, oracle, learned, or a client of
the inference service. One call turns what the robot saw into an AssemblyPlan. It lives below the skills,
with the models, because the learned policy and the inference service implement and serve it."""
from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from models.plan import AssemblyPlan
from perception.observation import Observation


class Policy(ABC):
    name: str = ""

    @abstractmethod
    def plan(self, obs: Observation, arms: tuple[str, str], rng: np.random.Generator) -> AssemblyPlan:
        """Grasps for `arms` (arms[0] takes the first part of `obs.parts`, arms[1] the second), the
        disassembly direction and the alignment transformation. Raise `PlanningError` when no plan exists."""


class PlanningError(RuntimeError):
    """The policy found no acceptable plan for this observation (a failure outcome, not a crash)."""
