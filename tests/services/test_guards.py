"""No input hangs or fools a service: real service processes on loopback, refusing what is over the
message bounds at once, stopping work at its deadline, withdrawing their token while their worker
cannot answer, and ending within a second on SIGTERM even mid-request. The affordance service runs
tests/services/slow_work.py's SlowPolicy, whose plan takes `observation.time` seconds."""
from __future__ import annotations

import dataclasses
import signal
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import psutil
import pytest
import yaml

from models.messages import PlanRequest, decode_plan, encode_plan_request
from perception.messages import MAX_FRAME_BYTES, MAX_PART_POINTS
from perception.observation import Observation, PartCloud
from perception.service import PerceptionClient
from tests.services.test_rpc import make_observation
from transport.codec import encode
from transport.rpc import ServiceError

SLOW_POLICY = f"{Path(__file__).with_name('slow_work.py')}:SlowPolicy"
DEADLINE_S = 1.0


@pytest.fixture
def slow_yaml(services_yaml) -> Path:
    """services_yaml with the slow policy, a 1 s affordance deadline and arms named east and west."""
    path, _ = services_yaml
    document = yaml.safe_load(path.read_text())
    document["services"]["affordance"]["policy"] = SLOW_POLICY
    document["services"]["deadline_s"] = {"affordance": DEADLINE_S}
    document["arms"] = [{"name": "east"}, {"name": "west"}]
    path.write_text(yaml.safe_dump(document))
    return path


def _request(seconds: float = 0.0, arms: tuple[str, str] = ("east", "west"), n: int = 64) -> bytes:
    obs = make_observation(n)
    return encode_plan_request(PlanRequest(dataclasses.replace(obs, time=seconds), arms, 1))


def _worker(service: subprocess.Popen) -> psutil.Process:
    """The service's worker child (not multiprocessing's resource tracker)."""
    children = [c for c in psutil.Process(service.pid).children() if "spawn_main" in " ".join(c.cmdline())]
    assert len(children) == 1, children
    return children[0]


def _wait_lost(monitor, within_s: float) -> None:
    started = time.monotonic()
    while monitor.lost() != ["affordance"]:
        assert time.monotonic() - started < within_s, f"the token stayed for {within_s} s"
        time.sleep(0.01)


def _refused(call, field: str, match: str, within_s: float = 0.5) -> None:
    started = time.monotonic()
    with pytest.raises(ServiceError, match=match) as info:
        call()
    assert info.value.field == field
    assert time.monotonic() - started < within_s


class Background(threading.Thread):
    """A call that will not succeed (it is stopped at its deadline, or by SIGTERM), run aside."""

    def __init__(self, call) -> None:
        super().__init__(daemon=True)
        self._call, self.error = call, None

    def run(self) -> None:
        try:
            self._call()
        except Exception as error:
            self.error = error

    def started(self) -> Background:
        self.start()
        time.sleep(0.3)  # the request reaches the worker
        return self


def test_over_the_bounds_is_refused_at_once_even_while_the_worker_is_busy(slow_yaml, children, client_session):
    children.serve("affordance", slow_yaml)
    side = client_session
    side.ready("affordance")
    busy = Background(lambda: side.client.call(side.keys.plan, _request(30.0), 5.0)).started()
    oversized = b"BIAS" + bytes(17 << 20)
    _refused(lambda: side.client.call(side.keys.plan, oversized, 5.0), "payload",
             f"{len(oversized)} bytes is over the limit of {16 << 20} bytes")
    _refused(lambda: side.client.call(side.keys.plan, _request(n=MAX_PART_POINTS + 1), 5.0),
             "observation.parts.piece_0.points", f"has {MAX_PART_POINTS + 1} rows; at most {MAX_PART_POINTS}")
    busy.join(5.0)
    assert isinstance(busy.error, ServiceError) and busy.error.field == "deadline"


def test_past_its_deadline_a_request_gets_the_deadline_reply_and_the_next_is_served(slow_yaml, children,
                                                                                   client_session):
    children.serve("affordance", slow_yaml)
    side = client_session
    side.ready("affordance")
    started = time.monotonic()
    with pytest.raises(ServiceError, match=rf"deadline exceeded \({DEADLINE_S:g} s\)") as info:
        side.client.call(side.keys.plan, _request(30.0), 5.0)
    assert info.value.field == "deadline"
    assert DEADLINE_S <= time.monotonic() - started < DEADLINE_S + 0.5
    _wait_lost(side.monitor, 1.0)  # while its worker restarts, the service cannot answer
    side.ready("affordance")
    plan = decode_plan(side.client.call(side.keys.plan, _request(0.0), 5.0))
    assert plan.source == "slow" and set(plan.grasps) == {"east", "west"}


def test_a_stopped_worker_takes_the_token_until_it_runs_again(slow_yaml, children, client_session):
    service = children.serve("affordance", slow_yaml)
    side = client_session
    side.ready("affordance")
    worker = _worker(service)
    worker.suspend()
    try:
        _wait_lost(side.monitor, 2.0)
    finally:
        worker.resume()
    assert side.monitor.wait_alive(2.0, ("affordance",)) == []
    assert decode_plan(side.client.call(side.keys.plan, _request(0.0), 5.0)).source == "slow"


def test_a_killed_worker_is_replaced_and_the_token_comes_back(slow_yaml, children, client_session):
    service = children.serve("affordance", slow_yaml)
    side = client_session
    side.ready("affordance")
    first = _worker(service)
    first.kill()
    _wait_lost(side.monitor, 2.0)
    assert side.monitor.wait_alive(8.0, ("affordance",)) == []
    assert _worker(service).pid != first.pid
    assert decode_plan(side.client.call(side.keys.plan, _request(0.0), 5.0)).source == "slow"


@pytest.mark.parametrize("work", ["sleep", "python"])
def test_sigterm_mid_request_ends_the_service_within_a_second(slow_yaml, children, client_session, work):
    document = yaml.safe_load(slow_yaml.read_text())
    document["services"]["affordance"]["params"] = {"work": work}
    slow_yaml.write_text(yaml.safe_dump(document))
    service = children.serve("affordance", slow_yaml)
    side = client_session
    side.ready("affordance")
    worker = _worker(service)
    busy = Background(lambda: side.client.call(side.keys.plan, _request(30.0), 5.0)).started()
    service.send_signal(signal.SIGTERM)
    stopped = time.monotonic()
    assert service.wait(timeout=1.0) == 0
    assert time.monotonic() - stopped < 1.0
    assert not worker.is_running() or worker.status() == psutil.STATUS_ZOMBIE
    busy.join(5.0)
    assert busy.error is not None


def test_arms_must_be_two_different_arms_of_the_robot(slow_yaml, children, client_session):
    children.serve("affordance", slow_yaml)
    side = client_session
    side.ready("affordance")
    _refused(lambda: side.client.call(side.keys.plan, _request(arms=("east", "east")), 5.0), "arms",
             "names 'east' twice")
    _refused(lambda: side.client.call(side.keys.plan, _request(arms=("east", "left")), 5.0), "arms",
             "'left' is not an arm of this robot; its arms: east, west")
    assert set(decode_plan(side.client.call(side.keys.plan, _request(), 5.0)).grasps) == {"east", "west"}


def test_normals_must_be_unit(slow_yaml, children, client_session):
    children.serve("affordance", slow_yaml)
    side = client_session
    side.ready("affordance")
    obs = make_observation(64)
    long = {**obs.parts, "piece_1": PartCloud(obs.parts["piece_1"].points, 5 * obs.parts["piece_1"].normals)}
    payload = encode_plan_request(PlanRequest(Observation(parts=long, scene=obs.scene, time=0.0), ("east", "west"), 1))
    _refused(lambda: side.client.call(side.keys.plan, payload, 5.0), "observation.parts.piece_1.normals",
             r"64 rows are not unit vectors \(\|norm - 1\| > 0.001; row 0 has norm 5")


def test_bad_frames_name_their_field(services_yaml, children, client_session, flat_frame):
    config_path, _ = services_yaml
    children.serve("perception", config_path)
    side = client_session
    side.ready("perception")
    perception = PerceptionClient(side.client, side.keys, 5.0)
    skewed = flat_frame.X_WC.copy()
    skewed[0, 1] = 0.5
    _refused(lambda: perception.observe(dataclasses.replace(flat_frame, X_WC=skewed)), "X_WC", "not a rigid transform")
    depth = flat_frame.depth.copy()
    depth[10, 10:13] = [-0.5, -np.inf, -1e-3]
    _refused(lambda: perception.observe(dataclasses.replace(flat_frame, depth=depth)), "depth",
             "contains 3 negative values")
    body = {"camera": "big", "time": 0.0, "rgb": np.zeros((1, 1, 3), np.uint8), "depth": np.zeros((1, 1)),
            "intrinsics": {"width": 4000, "height": 3000, "fx": 1.0, "fy": 1.0, "cx": 0.0, "cy": 0.0},
            "X_WC": np.eye(4), "labels": None, "label_names": {}}
    _refused(lambda: side.client.call(side.keys.observe, encode("frame", body), 5.0), "intrinsics",
             "4000x3000 is 12000000 pixels; at most 2304000")
    oversized = b"BIAS" + bytes(MAX_FRAME_BYTES)
    _refused(lambda: side.client.call(side.keys.observe, oversized, 5.0), "payload", "over the limit")
    assert perception.observe(flat_frame).parts["piece_0"].points.shape == (2048, 3)
