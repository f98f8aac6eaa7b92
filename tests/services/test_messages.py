from __future__ import annotations

import numpy as np
import pytest

from hw.types import CameraIntrinsics, Frame
from models.messages import PlanRequest, decode_plan, decode_plan_request, encode_plan, encode_plan_request
from models.plan import AssemblyPlan, GraspPose
from perception.messages import OBSERVATION, decode_frame, decode_observation, encode_frame, encode_observation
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
