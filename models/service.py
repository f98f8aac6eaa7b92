"""The inference service: an Observation (with the imaginary shape) in, an AssemblyPlan out, made by a
pluggable policy; and `ServicePolicy`, the client that makes the service look like any in-process
Policy to a skill. A service process splits the work: `decode_plan_request` checks the request, a worker
runs `work`, and `log_plan` logs the reply (runtime/services/routes.py)."""
from __future__ import annotations

from collections.abc import Collection

import numpy as np
import rerun as rr

from models.messages import PlanRequest, decode_plan, decode_plan_request, encode_plan, encode_plan_request
from models.plan import AssemblyPlan
from models.planner import PlanningError, Policy
from perception.colours import part_colour, score_colours
from perception.observation import Observation
from transport.codec import RequestError
from transport.keys import Keys
from transport.rpc import Client, ServiceError

NO_PLAN = "plan"  # the error field of a reply saying the policy found no plan (PlanningError)


class AffordanceService:
    """`arms`: the names a request's arms must be among (the robot's); None accepts any two distinct."""

    def __init__(self, policy: Policy, arms: Collection[str] | None = None) -> None:
        self._policy = policy
        self._arms = arms

    def work(self, payload: bytes) -> bytes:
        """The reply to a plan request (not logged): what a worker computes."""
        request = decode_plan_request(payload, self._arms)
        try:
            plan = self._policy.plan(request.observation, request.arms, np.random.default_rng(request.seed))
        except PlanningError as error:
            raise RequestError(NO_PLAN, str(error)) from None
        return encode_plan(plan)


def log_plan(rec: rr.RecordingStream, obs: Observation, plan: AssemblyPlan) -> None:
    rec.set_time("sim_time", duration=obs.time)
    for part, scores in plan.affordance.items():
        if part in obs.parts:
            rec.log(f"affordance/maps/{part}", rr.Points3D(obs.parts[part].points, colors=score_colours(scores),
                                                           radii=0.002))
    for index, (arm, grasp) in enumerate(plan.grasps.items()):
        rec.log(f"affordance/proposals/{arm}/grasp",
                rr.Arrows3D(origins=[grasp.X_WG[:3, 3] - 0.1 * grasp.approach], vectors=[0.1 * grasp.approach],
                            colors=[part_colour(index)], labels=[f"{arm} -> {grasp.part}"]))
        options = plan.candidates.get(arm, [])
        if options:
            rec.log(f"affordance/proposals/{arm}/candidate_x_axes",
                    rr.Arrows3D(origins=[g.X_WG[:3, 3] for g in options],
                                vectors=[0.04 * g.x_axis for g in options], colors=[part_colour(index)]))
    centre = np.mean([g.contact_point for g in plan.grasps.values()], axis=0)
    rec.log("affordance/proposals/disassembly_dir",
            rr.Arrows3D(origins=[centre], vectors=[0.1 * plan.disassembly_dir], labels=[plan.source]))
    rec.log("affordance/proposals/alignment",
            rr.Transform3D(translation=plan.alignment[:3, 3], mat3x3=plan.alignment[:3, :3]))


class ServicePolicy(Policy):
    """A Policy whose plans come from the inference service. The seed drawn from `rng` travels with
    the request, so a run is as reproducible as with the policy in-process."""

    name = "service"

    def __init__(self, client: Client, keys: Keys, timeout_s: float) -> None:
        self._client, self._keys, self._timeout = client, keys, timeout_s

    def plan(self, obs: Observation, arms: tuple[str, str], rng: np.random.Generator) -> AssemblyPlan:
        request = PlanRequest(observation=obs, arms=arms, seed=int(rng.integers(0, 2**63 - 1)))
        try:
            reply = self._client.call(self._keys.plan, encode_plan_request(request), self._timeout)
        except ServiceError as error:
            if error.field == NO_PLAN:
                raise PlanningError(error.message) from None
            raise
        return decode_plan(reply)
