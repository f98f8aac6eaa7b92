"""The perception service's messages on top of the codec: a Frame in, an Observation out. Each decoder
checks every field (presence, dtype, shape, finite values, non-empty clouds) and names the bad one in
its CodecError. docs/messages.md describes them."""
from __future__ import annotations

from typing import Any

from hw.types import CameraIntrinsics, Frame
from perception.observation import Observation, PartCloud
from transport import fields
from transport.codec import CodecError, decode, encode

FRAME, OBSERVATION = "frame", "observation"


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
    intr_body = fields.record(body, "intrinsics", "")
    intrinsics = CameraIntrinsics(width=int(fields.number(intr_body, "width", "intrinsics")),
                                  height=int(fields.number(intr_body, "height", "intrinsics")),
                                  **{k: fields.number(intr_body, k, "intrinsics") for k in ("fx", "fy", "cx", "cy")})
    height, width = intrinsics.height, intrinsics.width
    if intrinsics.fx <= 0 or intrinsics.fy <= 0:
        raise CodecError("intrinsics", f"focal lengths must be positive (fx={intrinsics.fx}, fy={intrinsics.fy})")
    depth = fields.array(body, "depth", "", kind="f", shape=(height, width), allow_inf=True)
    rgb = fields.array(body, "rgb", "", kind="u", shape=(height, width, 3), allow_empty=False)
    labels = None
    if fields.value(body, "labels", "") is not None:
        labels = fields.array(body, "labels", "", kind="iu", shape=(height, width))
    names_body = fields.record(body, "label_names", "")
    label_names = {}
    for key, name in names_body.items():
        if not key.lstrip("-").isdigit() or not isinstance(name, str):
            raise CodecError(f"label_names.{key}", "must map an integer label id to a part name")
        label_names[int(key)] = name
    return Frame(camera=fields.string(body, "camera", ""), time=fields.number(body, "time", ""), rgb=rgb, depth=depth,
                 intrinsics=intrinsics, X_WC=fields.pose(body, "X_WC", ""), labels=labels, label_names=label_names)


# ---- Observation -----------------------------------------------------------------------------------

def observation_body(obs: Observation) -> dict[str, Any]:
    return {
        "parts": {name: {"points": part.points, "normals": part.normals} for name, part in obs.parts.items()},
        "scene": obs.scene, "time": obs.time,
        "imaginary": dict(obs.imaginary),
        "poses": dict(obs.poses),
    }


def observation_from_body(body: Any, path: str) -> Observation:
    parts_body = fields.record(body, "parts", path)
    if not parts_body:
        raise CodecError(f"{path}.parts" if path else "parts", "is empty: no part was observed")
    parts = {}
    for name, part in parts_body.items():
        where = f"{path}.parts.{name}" if path else f"parts.{name}"
        points = fields.array(part, "points", where, kind="f", shape=(None, 3))
        normals = fields.array(part, "normals", where, kind="f", shape=(points.shape[0], 3))
        parts[name] = PartCloud(points=points, normals=normals)
    imaginary_body = fields.record(body, "imaginary", path)
    imaginary = {name: fields.array(imaginary_body, name, f"{path}.imaginary" if path else "imaginary", kind="f",
                              shape=(None, 3)) for name in imaginary_body}
    where = f"{path}.poses" if path else "poses"
    poses_body = fields.record(body, "poses", path) if isinstance(body, dict) and "poses" in body else {}
    poses = {name: fields.pose(poses_body, name, where) for name in poses_body}
    return Observation(parts=parts, scene=fields.array(body, "scene", path, kind="f", shape=(None, 3), allow_empty=True),
                       time=fields.number(body, "time", path), imaginary=imaginary, poses=poses)


def encode_observation(obs: Observation) -> bytes:
    return encode(OBSERVATION, observation_body(obs))


def decode_observation(payload: bytes) -> Observation:
    return observation_from_body(decode(payload, OBSERVATION).body, "")
