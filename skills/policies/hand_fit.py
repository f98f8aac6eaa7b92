"""Another planner's grasps fitted to the Panda hand before the runtime tries them.

The learned actor proposes a point, an approach axis and an x-axis per grasp, trained (at this machine's
scale) on too few interactions to place the fingers: on the 40 novel-instance episodes of 2026-12-23 its
raw grasps ended 37 in `pick` (fingers closing on nothing, an approach pushing the piece). `HandFitted`
keeps the proposer's order, direction and alignment, and turns each grasp about its approach (and moves
it along it) until the pads straddle material, as the heuristic's own grasps do; where none does, it
takes the heuristic's own grasp at a point near the proposed one (`HeuristicPolicy.fit_to_hand`)."""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from models.plan import AssemblyPlan, GraspPose
from models.planner import Policy
from perception.observation import Observation
from skills.policies.heuristic import HeuristicPolicy


class HandFitted(Policy):
    def __init__(self, proposer: Policy, fitter: HeuristicPolicy, radius_m: float = 0.05) -> None:
        self.proposer, self.fitter, self.radius_m = proposer, fitter, radius_m
        self.name = proposer.name

    def plan(self, obs: Observation, arms: tuple[str, str], rng: np.random.Generator) -> AssemblyPlan:
        plan = self.proposer.plan(obs, arms, rng)
        candidates = {arm: self.fitter.fit_to_hand(obs, plan, grasp.part, plan.candidates.get(arm) or [grasp], rng,
                                                   self.radius_m)
                      for arm, grasp in plan.grasps.items()}
        return replace(plan, grasps={arm: options[0] for arm, options in candidates.items()}, candidates=candidates)

    def regrasp(self, obs: Observation, plan: AssemblyPlan, arm: str, part: str,
                rng: np.random.Generator) -> list[GraspPose] | None:
        proposed = self.proposer.regrasp(obs, plan, arm, part, rng)
        return None if proposed is None else self.fitter.fit_to_hand(obs, plan, part, proposed, rng, self.radius_m)
