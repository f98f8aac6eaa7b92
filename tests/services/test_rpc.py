"""Two real processes on loopback: this test and a served perception or affordance service."""
from __future__ import annotations

import signal
import socket
import struct
import time

import numpy as np
import pytest
import rerun.chunk

from models.messages import PlanRequest, encode_plan_request
from models.service import ServicePolicy
from perception.messages import encode_frame
from perception.service import PerceptionClient
from skills.policies.heuristic import HeuristicPolicy
from transport.codec import encode
from transport.rpc import ServiceError, ServiceTimeoutError, ServiceUnavailableError

# A heuristic plan takes seconds on a busy 2-core machine: these tests check that the service answers, not how fast.
PLAN_TIMEOUT_S = 30.0


def make_observation(n: int = 256, nan: bool = False):
    from perception.observation import Observation, PartCloud

    rng = np.random.default_rng(3)
    parts = {}
    for i, name in enumerate(["piece_0", "piece_1"]):
        normals = rng.normal(size=(n, 3))
        normals[:, 2] = np.abs(normals[:, 2])  # the upper half of a ball: graspable from above
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        points = 0.04 * normals + [0.5, 0.3 * i - 0.15, 0.05]
        if nan and i == 1:
            points[7] = np.nan
        parts[name] = PartCloud(points=points, normals=normals)
    return Observation(parts=parts, scene=np.concatenate([p.points for p in parts.values()]), time=0.0)


def test_plan_round_trip_matches_the_in_process_policy(services_yaml, children, client_session):
    config_path, _ = services_yaml
    children.serve("affordance", config_path)
    side = client_session
    client, keys = side.client, side.keys
    side.ready("affordance")
    obs = make_observation()
    remote = ServicePolicy(client, keys, PLAN_TIMEOUT_S).plan(obs, ("left", "right"), np.random.default_rng(11))
    seed = int(np.random.default_rng(11).integers(0, 2**63 - 1))
    local = HeuristicPolicy().plan(obs, ("left", "right"), np.random.default_rng(seed))
    assert remote.source == "heuristic" and set(remote.grasps) == {"left", "right"}
    for arm in ("left", "right"):
        np.testing.assert_allclose(remote.grasps[arm].X_WG, local.grasps[arm].X_WG)
        assert len(remote.candidates[arm]) == len(local.candidates[arm]) >= 6
        for r, c in zip(remote.candidates[arm], local.candidates[arm]):
            np.testing.assert_allclose(r.X_WG, c.X_WG)
    np.testing.assert_allclose(remote.alignment, local.alignment)
    np.testing.assert_allclose(remote.disassembly_dir, local.disassembly_dir)


def _wrong_version(payload: bytes) -> bytes:
    return payload[:4] + struct.pack("<H", 99) + payload[6:]


def test_each_bad_payload_gets_an_error_reply_and_the_service_goes_on(services_yaml, children, client_session):
    config_path, _ = services_yaml
    children.serve("affordance", config_path)
    side = client_session
    client, keys = side.client, side.keys
    side.ready("affordance")
    good = encode_plan_request(PlanRequest(make_observation(), ("left", "right"), 1))
    bad = {
        "malformed": (b"\x00garbage\xff" * 10, "not a BiAssemble message"),
        "wrong version": (_wrong_version(good), "schema version 99 is not supported"),
        "NaN-filled": (encode_plan_request(PlanRequest(make_observation(nan=True), ("l", "r"), 1)),
                       "observation.parts.piece_1.points: contains 3 NaN values"),
        "empty": (b"", "empty payload"),
        "no parts": (encode("plan_request", {"observation": {"parts": {}, "scene": np.zeros((0, 3)), "time": 0.0,
                                                             "imaginary": {}}, "arms": ["l", "r"], "seed": 1}),
                     "observation.parts: is empty"),
    }
    for name, (payload, message) in bad.items():
        with pytest.raises(ServiceError, match=message.replace("(", r"\(")):
            client.call(keys.plan, payload, 5.0)
        assert client.call(keys.plan, good, PLAN_TIMEOUT_S).startswith(b"BIAS"), f"service stopped serving after {name}"


def test_a_slow_reply_is_a_timeout_not_a_hang(services_yaml, children, client_session, flat_frame):
    config_path, _ = services_yaml
    children.serve("perception", config_path)
    side = client_session
    client, keys = side.client, side.keys
    side.ready("perception")
    started = time.monotonic()
    with pytest.raises(ServiceTimeoutError, match="no reply within 0.01 s"):
        client.call(keys.observe, encode_frame(flat_frame), 0.01)
    assert time.monotonic() - started < 1.0
    obs = PerceptionClient(client, keys, 5.0).observe(flat_frame)  # and it still serves
    assert obs.parts["piece_0"].points.shape == (2048, 3)
    heights = obs.parts["piece_0"].points[:, 2]
    assert 0.2 - 1e-6 <= heights.min() and heights.max() <= 0.24 + 1e-6
    normals = obs.parts["piece_1"].normals  # a gently curved ramp facing up towards the camera
    assert normals[:, 2].min() > 0.97 and np.abs(normals[:, 0]).max() < 1e-3


def test_a_bad_frame_names_the_field(services_yaml, children, client_session, flat_frame):
    import dataclasses

    config_path, _ = services_yaml
    children.serve("perception", config_path)
    side = client_session
    client, keys = side.client, side.keys
    side.ready("perception")
    depth = flat_frame.depth.copy()
    depth[5, 5] = np.nan
    with pytest.raises(ServiceError, match="depth: contains 1 NaN values"):
        PerceptionClient(client, keys, 5.0).observe(dataclasses.replace(flat_frame, depth=depth))
    hidden = dataclasses.replace(flat_frame, label_names={1: "piece_0", 2: "piece_1", 9: "piece_9"})
    with pytest.raises(ServiceError, match="frame: part 'piece_9' .* 0 visible points"):
        PerceptionClient(client, keys, 5.0).observe(hidden)


def test_nothing_serving_is_reported_at_once(client_session):
    side = client_session
    client, keys = side.client, side.keys
    started = time.monotonic()
    with pytest.raises(ServiceUnavailableError, match="no service answers"):
        client.call(keys.plan, b"x", 5.0)
    assert time.monotonic() - started < 1.0


@pytest.mark.parametrize("kind", ["perception", "affordance"])
def test_a_served_process_exits_cleanly_on_sigterm(services_yaml, children, kind):
    config_path, _ = services_yaml
    proc = children.serve(kind, config_path)
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=5) == 0


def test_a_taken_port_is_a_clear_startup_error(services_yaml, children):
    config_path, config = services_yaml
    port = int(config.perception.endpoint.rsplit(":", 1)[1])
    with socket.socket() as blocker:
        blocker.bind(("127.0.0.1", port))
        blocker.listen()
        result = children.run("perception", config_path)
    assert result.returncode == 2
    assert f"perception service cannot listen on tcp/127.0.0.1:{port} (services.perception.endpoint)" in result.stderr


def test_the_service_records_what_it_produced(services_yaml, children, client_session, flat_frame, tmp_path):
    config_path, _ = services_yaml
    rrd = tmp_path / "perception.rrd"
    proc = children.serve("perception", config_path, "--recording-id", "rec-42", "--rrd", str(rrd))
    side = client_session
    client, keys = side.client, side.keys
    side.ready("perception")
    PerceptionClient(client, keys, 5.0).observe(flat_frame)
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=5) == 0
    reader = rerun.chunk.RrdReader(str(rrd))
    assert [(e.application_id, e.recording_id) for e in reader.recordings()] == [("biassemble", "rec-42")]
    chunks = {str(c.entity_path): c for c in reader.stream().to_chunks()}
    for part in ("piece_0", "piece_1"):
        batch = chunks[f"/perception/flat/parts/{part}"].to_record_batch()
        positions = batch.column("Points3D:positions").to_pylist()[0]
        assert len(positions) == 2048
    assert "/perception/flat/scene" in chunks
