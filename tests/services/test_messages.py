from __future__ import annotations

import numpy as np
import pytest

from hw.types import CameraIntrinsics, Frame
from models.messages import (MAX_PLAN_REQUEST_BYTES, PlanRequest, decode_plan, decode_plan_request, encode_plan,
                             encode_plan_request)
from models.plan import AssemblyPlan, GraspPose
from perception.messages import (MAX_FRAME_BYTES, MAX_IMAGINARY_POINTS, MAX_PART_POINTS, MAX_PARTS, MAX_SCENE_POINTS,
                                 NORMAL_TOLERANCE, OBSERVATION, decode_frame, decode_observation, encode_frame,
                                 encode_observation)
from perception.observation import Observation, PartCloud
from transport.codec import CodecError, encode


def make_observation(n: int = 64, seed: int = 0) -> Observation:
    rng = np.random.default_rng(seed)
    parts = {}
    for i, name in enumerate(["piece_0", "piece_1"]):
        normals = rng.normal(size=(n, 3))
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        parts[name] = PartCloud(points=0.05 * normals + [0, 0.2 * i - 0.1, 0.1], normals=normals)
    return Observation(parts=parts, scene=np.concatenate([p.points for p in parts.values()]), time=1.25,
                       imaginary={name: p.points - [0, 0.2 * i - 0.1, 0.1] + [0, 0.05 * i, 0]
                                  for i, (name, p) in enumerate(parts.items())})


def test_frame_round_trip():
    h, w = 6, 8
    frame = Frame(camera="cam", time=0.1, rgb=np.full((h, w, 3), 7, np.uint8),
                  depth=np.where(np.eye(h, w) > 0, np.inf, 0.7).astype(np.float32),
                  intrinsics=CameraIntrinsics(w, h, 10.0, 11.0, 4.0, 3.0), X_WC=np.eye(4),
                  labels=np.arange(h * w, dtype=np.int32).reshape(h, w), label_names={3: "piece_0", 4: "piece_1"})
    out = decode_frame(encode_frame(frame))
    assert out.camera == "cam" and out.intrinsics == frame.intrinsics and out.label_names == frame.label_names
    np.testing.assert_array_equal(out.depth, frame.depth)
    np.testing.assert_array_equal(out.labels, frame.labels)


def test_observation_and_plan_round_trip():
    obs = make_observation()
    pose = np.eye(4)
    pose[:3, 3] = [0.1, -0.2, 0.03]
    obs = Observation(parts=obs.parts, scene=obs.scene, time=obs.time, imaginary=obs.imaginary,
                      poses={"piece_0": pose})
    out = decode_observation(encode_observation(obs))
    for name in obs.parts:
        np.testing.assert_array_equal(out.parts[name].points, obs.parts[name].points)
        np.testing.assert_array_equal(out.imaginary[name], obs.imaginary[name])
    assert list(out.poses) == ["piece_0"]
    np.testing.assert_array_equal(out.poses["piece_0"], pose)
    request = decode_plan_request(encode_plan_request(PlanRequest(obs, ("left", "right"), 42)))
    assert request.arms == ("left", "right") and request.seed == 42
    grasp = GraspPose(part="piece_0", X_WG=np.eye(4), contact_point=np.zeros(3), score=0.5)
    plan = AssemblyPlan(grasps={"left": grasp}, disassembly_dir=np.array([0, 1.0, 0]), alignment=np.eye(4),
                        affordance={"piece_0": np.linspace(0, 1, 64)}, candidates={"left": [grasp, grasp]},
                        source="test")
    back = decode_plan(encode_plan(plan))
    assert back.grasps["left"].score == 0.5 and back.source == "test" and len(back.candidates["left"]) == 2
    np.testing.assert_array_equal(back.affordance["piece_0"], plan.affordance["piece_0"])


def _observation_body(obs: Observation) -> dict:
    return {"parts": {k: {"points": v.points, "normals": v.normals} for k, v in obs.parts.items()},
            "scene": obs.scene, "time": obs.time, "imaginary": {}}


@pytest.mark.parametrize(("mutate", "field", "problem"), [
    (lambda b: b["parts"]["piece_1"]["points"].__setitem__((3, 1), np.nan), "parts.piece_1.points", "NaN"),
    (lambda b: b["parts"].clear(), "parts", "no part was observed"),
    (lambda b: b["parts"]["piece_0"].__setitem__("points", np.zeros((0, 3))), "parts.piece_0.points", "empty"),
    (lambda b: b["parts"]["piece_0"].__setitem__("normals", np.zeros((5, 3))), "parts.piece_0.normals", "shape"),
    (lambda b: b["parts"]["piece_0"].pop("normals"), "parts.piece_0.normals", "missing"),
    (lambda b: b.__setitem__("time", "soon"), "time", "must be a number"),
    (lambda b: b.__setitem__("poses", {"piece_0": 2 * np.eye(4)}), "poses.piece_0", "not a rigid transform"),
])
def test_bad_observations_name_the_field(mutate, field, problem):
    body = _observation_body(make_observation())
    body = {**body, "parts": {k: {kk: np.array(vv) for kk, vv in v.items()} for k, v in body["parts"].items()}}
    mutate(body)
    with pytest.raises(CodecError, match=problem) as info:
        decode_observation(encode(OBSERVATION, body))
    assert info.value.field == field


# ---- bounds: each refused before any work, with the field named --------------------------------------

def _frame_body(h: int = 6, w: int = 8) -> dict:
    return {"camera": "cam", "time": 0.0, "rgb": np.zeros((h, w, 3), np.uint8), "depth": np.full((h, w), 0.5),
            "intrinsics": {"width": w, "height": h, "fx": 10.0, "fy": 10.0, "cx": 4.0, "cy": 3.0},
            "X_WC": np.eye(4), "labels": None, "label_names": {}}


def _refused(decoder, payload: bytes, field: str, problem: str) -> None:
    with pytest.raises(CodecError, match=problem) as info:
        decoder(payload)
    assert info.value.field == field


@pytest.mark.parametrize(("mutate", "field", "problem"), [
    (lambda b: b["depth"].__setitem__((1, 2), -0.1), "depth", "contains 1 negative values"),
    (lambda b: b["depth"].__setitem__((1, 2), -np.inf), "depth", "contains 1 negative values"),
    (lambda b: b["intrinsics"].update(width=8.5), "intrinsics.width", "must be an integer"),
    (lambda b: b["intrinsics"].update(width=4000, height=3000), "intrinsics", "12000000 pixels; at most 2304000"),
    (lambda b: b["intrinsics"].update(height=0), "intrinsics.height", "must be an integer in"),
    (lambda b: b.__setitem__("label_names", {str(i): f"p{i}" for i in range(9)}), "label_names", "at most 8"),
    (lambda b: b.__setitem__("X_WC", np.diag([1.0, 1.0, -1.0, 1.0])), "X_WC", "not a rigid transform"),
    (lambda b: b.__setitem__("X_WC", np.zeros((3, 3))), "X_WC", "shape"),
])
def test_bad_frames_name_the_field(mutate, field, problem):
    body = _frame_body()
    mutate(body)
    _refused(decode_frame, encode("frame", body), field, problem)


def test_depth_zero_and_infinity_are_no_measurement_and_integral_floats_are_sizes():
    body = _frame_body()
    body["depth"][0, :2] = [0.0, np.inf]
    body["intrinsics"].update(width=8.0, height=6.0)
    frame = decode_frame(encode("frame", body))
    assert frame.intrinsics.width == 8 and frame.depth[0, 1] == np.inf


def test_payloads_over_the_byte_bounds_are_refused_before_decoding():
    _refused(decode_frame, b"\xff" * (MAX_FRAME_BYTES + 1), "payload", f"over the limit of {MAX_FRAME_BYTES} bytes")
    _refused(decode_plan_request, b"\xff" * (MAX_PLAN_REQUEST_BYTES + 1), "payload",
             f"over the limit of {MAX_PLAN_REQUEST_BYTES} bytes for a 'plan_request' message")


def test_the_largest_requests_within_the_bounds_fit_the_byte_bounds():
    n = MAX_PART_POINTS
    unit = np.tile([0.0, 0.0, 1.0], (n, 1))
    parts = {f"p{i}": PartCloud(points=np.zeros((n, 3)), normals=unit) for i in range(MAX_PARTS)}
    obs = Observation(parts=parts, scene=np.zeros((MAX_SCENE_POINTS, 3)), time=0.0,
                      imaginary={name: np.zeros((MAX_IMAGINARY_POINTS, 3)) for name in parts},
                      poses={name: np.eye(4) for name in parts})
    assert len(encode_plan_request(PlanRequest(obs, ("a", "b"), 0))) <= MAX_PLAN_REQUEST_BYTES
    h, w = 1200, 1920
    body = {**_frame_body(h, w), "depth": np.zeros((h, w)), "labels": np.zeros((h, w), np.int64)}
    assert len(encode("frame", body)) <= MAX_FRAME_BYTES


@pytest.mark.parametrize(("mutate", "field", "problem"), [
    (lambda b: b["parts"]["piece_0"].__setitem__("points", np.zeros((MAX_PART_POINTS + 1, 3))),
     "parts.piece_0.points", f"has {MAX_PART_POINTS + 1} rows; at most {MAX_PART_POINTS}"),
    (lambda b: b.__setitem__("scene", np.zeros((MAX_SCENE_POINTS + 1, 3))), "scene", "at most"),
    (lambda b: b.__setitem__("imaginary", {"piece_0": np.zeros((MAX_IMAGINARY_POINTS + 1, 3))}), "imaginary.piece_0",
     f"at most {MAX_IMAGINARY_POINTS}"),
    (lambda b: b["parts"].update({f"extra_{i}": b["parts"]["piece_0"] for i in range(MAX_PARTS - 1)}), "parts",
     f"has {MAX_PARTS + 1} parts; at most {MAX_PARTS}"),
    (lambda b: b["parts"]["piece_1"]["normals"].__setitem__(2, [0.0, 0.0, 1.002]), "parts.piece_1.normals",
     r"1 rows are not unit vectors \(\|norm - 1\| > 0.001; row 2 has norm 1.002\)"),
    (lambda b: b["parts"]["piece_0"].__setitem__("normals", np.zeros((64, 3))), "parts.piece_0.normals",
     "64 rows are not unit vectors"),
])
def test_observations_over_the_bounds_name_the_field(mutate, field, problem):
    body = _observation_body(make_observation())
    body = {**body, "parts": {k: {kk: np.array(vv) for kk, vv in v.items()} for k, v in body["parts"].items()}}
    mutate(body)
    _refused(decode_observation, encode(OBSERVATION, body), field, problem)


def test_normals_unit_within_the_tolerance_pass():
    obs = make_observation()
    nearly = {name: PartCloud(p.points, p.normals * (1 + 0.9 * NORMAL_TOLERANCE)) for name, p in obs.parts.items()}
    out = decode_observation(encode_observation(Observation(parts=nearly, scene=obs.scene, time=0.0)))
    assert set(out.parts) == {"piece_0", "piece_1"}


@pytest.mark.parametrize(("arms", "known", "problem"), [
    (["left", "left"], None, "names 'left' twice; the two arms must differ"),
    (["left", "middle"], ("left", "right"), "'middle' is not an arm of this robot; its arms: left, right"),
    (["left"], None, "must be two arm names"),
    (["left", ""], None, "must be two arm names"),
])
def test_arms_must_be_two_distinct_known_names(arms, known, problem):
    payload = encode("plan_request", {"observation": _observation_body(make_observation()), "arms": arms, "seed": 0})
    _refused(lambda p: decode_plan_request(p, known), payload, "arms", problem)


def test_known_arms_in_any_order_are_accepted():
    payload = encode_plan_request(PlanRequest(make_observation(), ("right", "left"), 3))
    assert decode_plan_request(payload, ("left", "right")).arms == ("right", "left")
