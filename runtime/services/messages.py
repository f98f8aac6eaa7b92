"""The typed messages the services exchange, on top of the codec: each decoder checks every field
(presence, dtype, shape, finite values, non-empty clouds) and names the bad one in its CodecError."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from hw.types import CameraIntrinsics, Frame
from perception.observation import Observation, PartCloud
from runtime.services.codec import CodecError, decode, encode
from skills.plan import AssemblyPlan, GraspPose

FRAME, OBSERVATION, PLAN_REQUEST, PLAN, ERROR, EMPTY = (
    "frame", "observation", "plan_request", "plan", "error", "empty")


@dataclass(frozen=True)
class PlanRequest:
    observation: Observation
    arms: tuple[str, str]
    seed: int


# ---- field readers -------------------------------------------------------------------------------

def _get(body: Any, key: str, path: str) -> Any:
    if not isinstance(body, dict):
        raise CodecError(path, f"must be a record, got {type(body).__name__}")
    if key not in body:
        raise CodecError(f"{path}.{key}" if path else key, "missing")
    return body[key]


def _array(body: Any, key: str, path: str, *, kind: str, shape: tuple[int | None, ...],
           allow_empty: bool = False, allow_inf: bool = False) -> np.ndarray:
    """`kind` is a numpy dtype kind set ('f' float, 'iu' integer, 'u' unsigned); None in `shape` = any."""
    where = f"{path}.{key}" if path else key
    value = _get(body, key, path)
    if not isinstance(value, np.ndarray):
        raise CodecError(where, f"must be an array, got {type(value).__name__}")
    if value.dtype.kind not in kind:
        raise CodecError(where, f"dtype {value.dtype} is wrong; expected kind {kind!r}")
    if value.ndim != len(shape) or any(want is not None and got != want for got, want in zip(value.shape, shape)):
        pretty = tuple("N" if n is None else n for n in shape)
        raise CodecError(where, f"shape {value.shape} is wrong; expected {pretty}")
    if value.size == 0 and not allow_empty:
        raise CodecError(where, "is empty")
    if value.dtype.kind == "f":
        if np.isnan(value).any():
            raise CodecError(where, f"contains {int(np.isnan(value).sum())} NaN values")
        if not allow_inf and np.isinf(value).any():
            raise CodecError(where, f"contains {int(np.isinf(value).sum())} infinite values")
    return value


def _number(body: Any, key: str, path: str) -> float:
    value = _get(body, key, path)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise CodecError(f"{path}.{key}" if path else key, f"must be a number, got {value!r}")
    return float(value)


def _string(body: Any, key: str, path: str) -> str:
    value = _get(body, key, path)
    if not isinstance(value, str) or not value:
        raise CodecError(f"{path}.{key}" if path else key, f"must be a non-empty string, got {value!r}")
    return value


def _record(body: Any, key: str, path: str) -> dict[str, Any]:
    value = _get(body, key, path)
    if not isinstance(value, dict):
        raise CodecError(f"{path}.{key}" if path else key, f"must be a record, got {type(value).__name__}")
    return value


def _pose(body: Any, key: str, path: str) -> np.ndarray:
    pose = _array(body, key, path, kind="f", shape=(4, 4)).astype(np.float64)
    rotation = pose[:3, :3]
    if not np.allclose(pose[3], [0, 0, 0, 1], atol=1e-9) or not np.allclose(rotation.T @ rotation, np.eye(3), atol=1e-4):
        raise CodecError(f"{path}.{key}", "is not a rigid transform (rotation not orthonormal or last row not 0 0 0 1)")
    return pose


# ---- Frame -----------------------------------------------------------------------------------------

def encode_frame(frame: Frame) -> bytes:
    intr = frame.intrinsics
    body: dict[str, Any] = {
        "camera": frame.camera, "time": frame.time, "rgb": frame.rgb, "depth": frame.depth,
        "intrinsics": {"width": intr.width, "height": intr.height, "fx": intr.fx, "fy": intr.fy,
                       "cx": intr.cx, "cy": intr.cy},
        "X_WC": frame.X_WC, "labels": frame.labels,
        "label_names": {str(k): v for k, v in frame.label_names.items()},
    }
    return encode(FRAME, body)


def decode_frame(payload: bytes) -> Frame:
    body = decode(payload, FRAME).body
    intr_body = _record(body, "intrinsics", "")
    intrinsics = CameraIntrinsics(width=int(_number(intr_body, "width", "intrinsics")),
                                  height=int(_number(intr_body, "height", "intrinsics")),
                                  **{k: _number(intr_body, k, "intrinsics") for k in ("fx", "fy", "cx", "cy")})
    height, width = intrinsics.height, intrinsics.width
    if intrinsics.fx <= 0 or intrinsics.fy <= 0:
        raise CodecError("intrinsics", f"focal lengths must be positive (fx={intrinsics.fx}, fy={intrinsics.fy})")
    depth = _array(body, "depth", "", kind="f", shape=(height, width), allow_inf=True)
    rgb = _array(body, "rgb", "", kind="u", shape=(height, width, 3), allow_empty=False)
    labels = None
    if _get(body, "labels", "") is not None:
        labels = _array(body, "labels", "", kind="iu", shape=(height, width))
    names_body = _record(body, "label_names", "")
    label_names = {}
    for key, name in names_body.items():
        if not key.lstrip("-").isdigit() or not isinstance(name, str):
            raise CodecError(f"label_names.{key}", "must map an integer label id to a part name")
        label_names[int(key)] = name
    return Frame(camera=_string(body, "camera", ""), time=_number(body, "time", ""), rgb=rgb, depth=depth,
                 intrinsics=intrinsics, X_WC=_pose(body, "X_WC", ""), labels=labels, label_names=label_names)


# ---- Observation -----------------------------------------------------------------------------------

def observation_body(obs: Observation) -> dict[str, Any]:
    return {
        "parts": {name: {"points": part.points, "normals": part.normals} for name, part in obs.parts.items()},
        "scene": obs.scene, "time": obs.time,
        "imaginary": dict(obs.imaginary),
        "poses": dict(obs.poses),
    }


def observation_from_body(body: Any, path: str) -> Observation:
    parts_body = _record(body, "parts", path)
    if not parts_body:
        raise CodecError(f"{path}.parts" if path else "parts", "is empty: no part was observed")
    parts = {}
    for name, part in parts_body.items():
        where = f"{path}.parts.{name}" if path else f"parts.{name}"
        points = _array(part, "points", where, kind="f", shape=(None, 3))
        normals = _array(part, "normals", where, kind="f", shape=(points.shape[0], 3))
        parts[name] = PartCloud(points=points, normals=normals)
    imaginary_body = _record(body, "imaginary", path)
    imaginary = {name: _array(imaginary_body, name, f"{path}.imaginary" if path else "imaginary", kind="f",
                              shape=(None, 3)) for name in imaginary_body}
    where = f"{path}.poses" if path else "poses"
    poses_body = _record(body, "poses", path) if isinstance(body, dict) and "poses" in body else {}
    poses = {name: _pose(poses_body, name, where) for name in poses_body}
    return Observation(parts=parts, scene=_array(body, "scene", path, kind="f", shape=(None, 3), allow_empty=True),
                       time=_number(body, "time", path), imaginary=imaginary, poses=poses)


def encode_observation(obs: Observation) -> bytes:
    return encode(OBSERVATION, observation_body(obs))


def decode_observation(payload: bytes) -> Observation:
    return observation_from_body(decode(payload, OBSERVATION).body, "")


# ---- PlanRequest -----------------------------------------------------------------------------------

def encode_plan_request(request: PlanRequest) -> bytes:
    return encode(PLAN_REQUEST, {"observation": observation_body(request.observation),
                                 "arms": list(request.arms), "seed": int(request.seed)})


def decode_plan_request(payload: bytes) -> PlanRequest:
    body = decode(payload, PLAN_REQUEST).body
    arms = _get(body, "arms", "")
    if not (isinstance(arms, list) and len(arms) == 2 and all(isinstance(a, str) and a for a in arms)):
        raise CodecError("arms", f"must be two arm names, got {arms!r}")
    seed = _get(body, "seed", "")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise CodecError("seed", f"must be a non-negative integer, got {seed!r}")
    observation = observation_from_body(_record(body, "observation", ""), "observation")
    if len(observation.parts) < 2:
        raise CodecError("observation.parts", f"needs two parts, got {sorted(observation.parts)}")
    return PlanRequest(observation=observation, arms=(arms[0], arms[1]), seed=seed)


# ---- AssemblyPlan ----------------------------------------------------------------------------------

def _grasp_body(grasp: GraspPose) -> dict[str, Any]:
    return {"part": grasp.part, "X_WG": grasp.X_WG, "contact_point": grasp.contact_point,
            "score": None if np.isnan(grasp.score) else float(grasp.score)}


def _grasp_from(body: Any, path: str) -> GraspPose:
    score = _get(body, "score", path)
    if score is not None and (isinstance(score, bool) or not isinstance(score, (int, float))):
        raise CodecError(f"{path}.score", f"must be a number or null, got {score!r}")
    return GraspPose(part=_string(body, "part", path), X_WG=_pose(body, "X_WG", path),
                     contact_point=_array(body, "contact_point", path, kind="f", shape=(3,)),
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
    grasps_body = _record(body, "grasps", "")
    direction = _array(body, "disassembly_dir", "", kind="f", shape=(3,))
    if abs(float(np.linalg.norm(direction)) - 1.0) > 1e-3:
        raise CodecError("disassembly_dir", f"must be a unit vector (norm {np.linalg.norm(direction):.4f})")
    affordance_body = _record(body, "affordance", "")
    candidates_body = _record(body, "candidates", "")
    return AssemblyPlan(
        grasps={arm: _grasp_from(g, f"grasps.{arm}") for arm, g in grasps_body.items()},
        disassembly_dir=direction, alignment=_pose(body, "alignment", ""),
        affordance={part: _array(affordance_body, part, "affordance", kind="f", shape=(None,))
                    for part in affordance_body},
        candidates={arm: [_grasp_from(g, f"candidates.{arm}[{i}]") for i, g in enumerate(gs)]
                    for arm, gs in candidates_body.items()},
        source=str(_get(body, "source", "")))


# ---- error replies ---------------------------------------------------------------------------------

def encode_error(field: str, message: str) -> bytes:
    return encode(ERROR, {"field": field, "message": message})


def decode_error(payload: bytes) -> tuple[str, str]:
    """(field, message) of an error reply; a reply that is not one of ours is reported as it is."""
    try:
        body = decode(payload, ERROR).body
        return str(body.get("field", "")), str(body.get("message", ""))
    except CodecError:
        return "", bytes(payload[:500]).decode("utf-8", "replace")
