"""Three real processes on loopback: this test as the runtime, and the two services it launches."""
from __future__ import annotations

import signal
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

from models.service import ServicePolicy
from perception.service import PerceptionClient
from runtime.services.config import ServicesConfig
from runtime.services.launch import ServiceStartError, connect_services
from transport.rpc import ServiceTimeoutError, ServiceUnavailableError


def _external(config: ServicesConfig) -> ServicesConfig:
    return config.model_copy(update={"launch": "external"})


def _wait_lost(monitor, timeout: float) -> list[str]:
    deadline = time.monotonic() + timeout
    while not monitor.lost() and time.monotonic() < deadline:
        time.sleep(0.001)
    return monitor.lost()


def test_auto_launch_serves_loses_and_recovers_a_service(services_yaml, children, flat_frame, tmp_path):
    config_path, config = services_yaml
    with connect_services(config_path, config, recording_id="run-1", run_dir=tmp_path / "run") as conn:
        assert set(conn.children) == {"perception", "affordance"} and conn.monitor.lost() == []
        perception = PerceptionClient(conn.client, conn.keys, conn.timeout_s)
        policy = ServicePolicy(conn.client, conn.keys, conn.timeout_s)
        obs = perception.observe(flat_frame)
        plan = policy.plan(obs, ("left", "right"), np.random.default_rng(0))
        assert plan.grasps["left"].part == "piece_0" and plan.grasps["right"].part == "piece_1"

        # Killed mid-episode: the monitor reports it within 1 s; the other service keeps serving.
        conn.children["perception"].send_signal(signal.SIGKILL)
        killed = time.monotonic()
        assert _wait_lost(conn.monitor, 1.0) == ["perception"]
        assert time.monotonic() - killed < 1.0
        with pytest.raises((ServiceUnavailableError, ServiceTimeoutError)):
            perception.observe(flat_frame)
        assert policy.plan(obs, ("left", "right"), np.random.default_rng(0)).source == "heuristic"

        # Restarted: the session redials it, the token comes back, requests succeed again.
        children.serve("perception", config_path)
        assert conn.monitor.wait_alive(5.0, ("perception",)) == []
        assert conn.monitor.lost() == []
        assert perception.observe(flat_frame).parts["piece_1"].points.shape == (2048, 3)
        launched = dict(conn.children)
    # Stopped at the end: the surviving child exited on SIGTERM.
    assert launched["affordance"].poll() == 0
    for name in ("perception", "affordance"):
        assert (tmp_path / "run" / f"{name}.rrd").stat().st_size > 0
    assert "affordance service ready" in (tmp_path / "run" / "affordance.log").read_text()


def test_external_with_nothing_running_fails_fast_naming_the_services(services_yaml, tmp_path, monkeypatch):
    config_path, config = services_yaml
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # where connect_services makes its own log folder
    started = time.monotonic()
    with pytest.raises(ServiceStartError) as info:
        with connect_services(config_path, _external(config)):
            pass
    assert time.monotonic() - started < config.liveliness.connect_timeout_s + 2.0
    message = str(info.value)
    assert f"perception service at {config.perception.endpoint}" in message
    assert f"affordance service at {config.affordance.endpoint}" in message
    assert "runtime serve perception" in message
    assert not list(tmp_path.glob("biassemble-services-*"))  # no child failed: its own folder is gone


def test_external_connects_to_running_services_and_names_the_missing_one(services_yaml, children, flat_frame):
    config_path, config = services_yaml
    children.serve("perception", config_path)
    with pytest.raises(ServiceStartError, match="no live affordance service") as info:
        with connect_services(config_path, _external(config)):
            pass
    assert "perception service at" not in str(info.value)
    children.serve("affordance", config_path)
    with connect_services(config_path, _external(config)) as conn:
        assert conn.children == {}
        assert PerceptionClient(conn.client, conn.keys, 5.0).observe(flat_frame).time == flat_frame.time


def test_a_child_that_dies_at_start_is_reported_with_its_log(services_yaml, tmp_path: Path):
    config_path, config = services_yaml
    broken = config.model_copy(update={"affordance": config.affordance.model_copy(update={"policy": "nope:Nothing"})})
    config_path.write_text(config_path.read_text().replace("affordance:\n", "affordance:\n    policy: nope:Nothing\n"))
    with pytest.raises(ServiceStartError,
                       match=r"affordance service exited with code 2[\s\S]*policy 'nope:Nothing': cannot import 'nope'"):
        with connect_services(config_path, broken, run_dir=tmp_path / "run"):
            pass
