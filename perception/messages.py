"""The perception service's messages on top of the codec: a Frame in, an Observation out. Each decoder
checks every field (presence, dtype, shape, finite values, non-empty clouds, the bounds below) and
names the bad one in its CodecError. docs/messages.md describes them."""
from __future__ import annotations

from typing import Any

from hw.types import CameraIntrinsics, Frame
from perception.observation import Observation, PartCloud
from transport import fields
from transport.codec import CodecError, decode, encode

FRAME, OBSERVATION = "frame", "observation"

# The bounds a message must keep (docs/messages.md, "Bounds"): generous for real use (the runtime sends
# 2048 points per part; cameras give 640x480 to 1920x1080) and small enough that no request holds a
# service for long. A size is checked before what it sizes is read.
MAX_FRAME_PIXELS = 1920 * 1200
MAX_FRAME_BYTES = 48 << 20  # a frame of MAX_FRAME_PIXELS with 8-byte depth and labels fits
MAX_PARTS = 8
MAX_PART_POINTS = 16384
MAX_SCENE_POINTS = 65536
MAX_IMAGINARY_POINTS = 16384  # per part
NORMAL_TOLERANCE = 1e-3  # |norm - 1| of a unit normal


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
    body = decode(payload, FRAME, MAX_FRAME_BYTES).body
    intr_body = fields.record(body, "intrinsics", "")
    width = fields.integer(intr_body, "width", "intrinsics", low=1, high=MAX_FRAME_PIXELS)
    height = fields.integer(intr_body, "height", "intrinsics", low=1, high=MAX_FRAME_PIXELS)
    if width * height > MAX_FRAME_PIXELS:
        raise CodecError("intrinsics", f"{width}x{height} is {width * height} pixels; at most {MAX_FRAME_PIXELS} "
                                       "(1920x1200) are accepted")
    intrinsics = CameraIntrinsics(width=width, height=height,
                                  **{k: fields.number(intr_body, k, "intrinsics") for k in ("fx", "fy", "cx", "cy")})
    if intrinsics.fx <= 0 or intrinsics.fy <= 0:
        raise CodecError("intrinsics", f"focal lengths must be positive (fx={intrinsics.fx}, fy={intrinsics.fy})")
    depth = fields.array(body, "depth", "", kind="f", shape=(height, width), allow_inf=True)
    if (depth < 0).any():
        raise CodecError("depth", f"contains {int((depth < 0).sum())} negative values; a depth is >= 0 "
                                  "(0 or +inf = no measurement)")
    rgb = fields.array(body, "rgb", "", kind="u", shape=(height, width, 3), allow_empty=False)
    labels = None
    if fields.value(body, "labels", "") is not None:
        labels = fields.array(body, "labels", "", kind="iu", shape=(height, width))
    names_body = fields.record(body, "label_names", "")
    if len(names_body) > MAX_PARTS:
        raise CodecError("label_names", f"names {len(names_body)} parts; at most {MAX_PARTS} are accepted")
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


def _at_most_parts(record: dict[str, Any], where: str) -> dict[str, Any]:
    if len(record) > MAX_PARTS:
        raise CodecError(where, f"has {len(record)} parts; at most {MAX_PARTS} are accepted")
    return record


def observation_from_body(body: Any, path: str) -> Observation:
    at_parts = fields.field_path(path, "parts")
    parts_body = _at_most_parts(fields.record(body, "parts", path), at_parts)
    if not parts_body:
        raise CodecError(at_parts, "is empty: no part was observed")
    parts = {}
    for name, part in parts_body.items():
        where = fields.field_path(path, f"parts.{name}")
        points = fields.array(part, "points", where, kind="f", shape=(None, 3), max_rows=MAX_PART_POINTS)
        normals = fields.array(part, "normals", where, kind="f", shape=(points.shape[0], 3))
        parts[name] = PartCloud(points=points, normals=fields.unit_rows(normals, f"{where}.normals", NORMAL_TOLERANCE))
    scene = fields.array(body, "scene", path, kind="f", shape=(None, 3), allow_empty=True, max_rows=MAX_SCENE_POINTS)
    at_imaginary = fields.field_path(path, "imaginary")
    imaginary_body = _at_most_parts(fields.record(body, "imaginary", path), at_imaginary)
    imaginary = {name: fields.array(imaginary_body, name, at_imaginary, kind="f", shape=(None, 3),
                                    max_rows=MAX_IMAGINARY_POINTS) for name in imaginary_body}
    poses_body = fields.record(body, "poses", path) if isinstance(body, dict) and "poses" in body else {}
    at_poses = fields.field_path(path, "poses")
    poses = {name: fields.pose(poses_body, name, at_poses) for name in _at_most_parts(poses_body, at_poses)}
    return Observation(parts=parts, scene=scene, time=fields.number(body, "time", path), imaginary=imaginary,
                       poses=poses)


def encode_observation(obs: Observation) -> bytes:
    return encode(OBSERVATION, observation_body(obs))


def decode_observation(payload: bytes) -> Observation:
    return observation_from_body(decode(payload, OBSERVATION).body, "")
