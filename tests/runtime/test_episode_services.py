"""An episode with its services as real child processes on loopback: losing one mid-episode halts the
arms and ends the run with a verdict naming it; `launch: external` with nothing running fails fast."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import psutil
import pytest

from runtime.recording_reader import load_chunks, scalars, texts

pytestmark = pytest.mark.slow
MOVE_YAML = Path(__file__).resolve().parents[2] / "configs" / "move.yaml"
# Ports of their own, so this test never meets a service another test or a user left running.
PORTS = ["services.perception.endpoint=tcp/127.0.0.1:17547", "services.affordance.endpoint=tcp/127.0.0.1:17548",
         "services.prefix=test_episode_services"]


def sets(*items: str) -> list[str]:
    return [a for item in items for a in ("--set", item)]


def service_child(parent: psutil.Process, name: str) -> psutil.Process | None:
    for child in parent.children(recursive=True):
        try:
            cmd = child.cmdline()
        except psutil.NoSuchProcess:
            continue
        if "runtime.services.serve" in cmd and name in cmd:
            return child
    return None


def test_killing_a_service_mid_episode_halts_and_names_it(tmp_path):
    args = [sys.executable, "-m", "runtime.cli", "run", str(MOVE_YAML), "--out", str(tmp_path),
            *sets("services.launch=auto", *PORTS, "task.max_sim_time_s=600", "task.states.home.timeout_s=600",
                  "task.states.home.params.speed=0.01")]
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    parent = psutil.Process(proc.pid)
    try:
        deadline = time.time() + 120
        victim = None
        while time.time() < deadline and victim is None:
            runs = [d for d in tmp_path.iterdir() if d.is_dir()]
            # The services are up once the episode records ticks (the runtime waits for their tokens first).
            if runs and (runs[0] / "recording.rrd").exists() and (runs[0] / "recording.rrd").stat().st_size > 50_000:
                victim = service_child(parent, "perception")
            time.sleep(0.2)
        assert victim is not None, "the perception service child never came up"
        time.sleep(1.0)
        os.kill(victim.pid, signal.SIGKILL)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 1, out + err
    run_dir = next(d for d in tmp_path.iterdir() if d.is_dir())
    verdict = json.loads((run_dir / "verdict.json").read_text())
    assert verdict["status"] == "error" and "perception" in verdict["reason"] and "lost" in verdict["reason"]
    chunks = load_chunks(run_dir / "recording.rrd")
    assert any("lost the perception service" in t for t in texts(chunks, "/task/events"))
    _, t, dq = scalars(chunks, "/joints/left/dq/commanded")
    assert np.abs(dq[-1]).max() < 1e-6, "the arms are brought to rest"
    assert not service_child(parent, "affordance") if parent.is_running() else True


def test_external_services_missing_fail_fast_with_a_verdict(tmp_path):
    t0 = time.time()
    r = subprocess.run([sys.executable, "-m", "runtime.cli", "run", str(MOVE_YAML), "--out", str(tmp_path),
                        *sets("services.launch=external", "services.liveliness.connect_timeout_s=1.0", *PORTS)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 1
    assert time.time() - t0 < 30
    verdict = json.loads((next(d for d in tmp_path.iterdir() if d.is_dir()) / "verdict.json").read_text())
    assert verdict["status"] == "error"
    assert "perception service at tcp/127.0.0.1:17547" in verdict["reason"]
    assert "runtime serve" in verdict["reason"]
