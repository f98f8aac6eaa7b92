"""The inference service's messages on top of the codec: a PlanRequest (an Observation, the arms, a
seed) in, an AssemblyPlan out. Decoders name the bad field in their CodecError; docs/messages.md
describes them."""
from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass
from typing import Any

import numpy as np

from models.plan import AssemblyPlan, GraspPose
from perception.messages import observation_body, observation_from_body
from perception.observation import Observation
from transport import fields
from transport.codec import CodecError, decode, encode

PLAN_REQUEST, PLAN = "plan_request", "plan"
# A plan_request at perception.messages' bounds (8 parts of 16384 points and normals, the scene, the
# imaginary shape) is ~11 MB; docs/messages.md, "Bounds".
MAX_PLAN_REQUEST_BYTES = 16 << 20


@dataclass(frozen=True)
class PlanRequest:
    observation: Observation
    arms: tuple[str, str]
    seed: int


# ---- PlanRequest -----------------------------------------------------------------------------------

def encode_plan_request(request: PlanRequest) -> bytes:
    return encode(PLAN_REQUEST, {"observation": observation_body(request.observation),
                                 "arms": list(request.arms), "seed": int(request.seed)})


def decode_plan_request(payload: bytes, known_arms: Collection[str] | None = None) -> PlanRequest:
    """`known_arms`: the names `arms` may use (the robot's arms); None accepts any two distinct names."""
    body = decode(payload, PLAN_REQUEST, MAX_PLAN_REQUEST_BYTES).body
    arms = fields.value(body, "arms", "")
    if not (isinstance(arms, list) and len(arms) == 2 and all(isinstance(a, str) and a for a in arms)):
        raise CodecError("arms", f"must be two arm names, got {arms!r}")
    seed = fields.value(body, "seed", "")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise CodecError("seed", f"must be a non-negative integer, got {seed!r}")
    observation = observation_from_body(fields.record(body, "observation", ""), "observation")
    if len(observation.parts) < 2:
        raise CodecError("observation.parts", f"needs two parts, got {sorted(observation.parts)}")
    if arms[0] == arms[1]:
        raise CodecError("arms", f"names {arms[0]!r} twice; the two arms must differ")
    unknown = [a for a in arms if known_arms is not None and a not in known_arms]
    if unknown:
        raise CodecError("arms", f"{unknown[0]!r} is not an arm of this robot; its arms: {', '.join(known_arms)}")
    return PlanRequest(observation=observation, arms=(arms[0], arms[1]), seed=seed)


# ---- AssemblyPlan ----------------------------------------------------------------------------------

def _grasp_body(grasp: GraspPose) -> dict[str, Any]:
    return {"part": grasp.part, "X_WG": grasp.X_WG, "contact_point": grasp.contact_point,
            "score": None if np.isnan(grasp.score) else float(grasp.score)}


def _grasp_from(body: Any, path: str) -> GraspPose:
    score = fields.value(body, "score", path)
    if score is not None and (isinstance(score, bool) or not isinstance(score, (int, float))):
        raise CodecError(f"{path}.score", f"must be a number or null, got {score!r}")
    return GraspPose(part=fields.string(body, "part", path), X_WG=fields.pose(body, "X_WG", path),
                     contact_point=fields.array(body, "contact_point", path, kind="f", shape=(3,)),
                     score=float("nan") if score is None else float(score))


def encode_plan(plan: AssemblyPlan) -> bytes:
    return encode(PLAN, {
        "grasps": {arm: _grasp_body(g) for arm, g in plan.grasps.items()},
        "disassembly_dir": plan.disassembly_dir, "alignment": plan.alignment,
        "affordance": dict(plan.affordance),
        "candidates": {arm: [_grasp_body(g) for g in gs] for arm, gs in plan.candidates.items()},
        "source": plan.source,
    })


def decode_plan(payload: bytes) -> AssemblyPlan:
    body = decode(payload, PLAN).body
    grasps_body = fields.record(body, "grasps", "")
    direction = fields.array(body, "disassembly_dir", "", kind="f", shape=(3,))
    if abs(float(np.linalg.norm(direction)) - 1.0) > 1e-3:
        raise CodecError("disassembly_dir", f"must be a unit vector (norm {np.linalg.norm(direction):.4f})")
    affordance_body = fields.record(body, "affordance", "")
    candidates_body = fields.record(body, "candidates", "")
    return AssemblyPlan(
        grasps={arm: _grasp_from(g, f"grasps.{arm}") for arm, g in grasps_body.items()},
        disassembly_dir=direction, alignment=fields.pose(body, "alignment", ""),
        affordance={part: fields.array(affordance_body, part, "affordance", kind="f", shape=(None,))
                    for part in affordance_body},
        candidates={arm: [_grasp_from(g, f"candidates.{arm}[{i}]") for i, g in enumerate(gs)]
                    for arm, gs in candidates_body.items()},
        source=str(fields.value(body, "source", "")))
