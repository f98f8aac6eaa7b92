"""The review of a run whose perception service was killed mid-episode (`services.launch=auto`, the
service SIGKILLed while the task is in its computing state, as tests/runtime/test_loop.py does): an error
in that state, its cause the lost service, named from the verdict and the recording's own events."""
from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from runtime.review.analysis import review
from runtime.review.recording import load_run
from tests.fixtures.compute_skill import compute_config

pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parents[3]
# Ports and a key prefix of this test's own, so that it never meets another test's services.
SERVICES = ["services.launch=auto", "services.perception.endpoint=tcp/127.0.0.1:47571",
            "services.affordance.endpoint=tcp/127.0.0.1:47572", "services.prefix=test_review_loss"]


def provisional(out: Path) -> dict | None:
    for d in out.iterdir() if out.exists() else []:
        if (d / "verdict.json").is_file():
            try:
                return json.loads((d / "verdict.json").read_text())
            except json.JSONDecodeError:
                return None  # being rewritten
    return None


@pytest.fixture(scope="module")
def service_loss(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("loss")
    out = folder / "runs"
    args = [sys.executable, "-m", "runtime.cli", "run", str(compute_config(folder, seconds=120.0)), "--out", str(out)]
    for o in SERVICES:
        args += ["--set", o]
    proc = subprocess.Popen(args, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.time() + 120
        while not ((v := provisional(out)) and v.get("current_state") == "compute"):
            assert proc.poll() is None and time.time() < deadline, proc.communicate()
            time.sleep(0.05)
        time.sleep(1.0)
        perception = [p for p in psutil.Process(proc.pid).children(recursive=True)
                      if "perception" in " ".join(p.cmdline())]
        assert perception, "services.launch=auto starts the perception service"
        perception[0].kill()
        proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 1
    return next(d for d in out.iterdir() if d.is_dir())


def test_a_lost_service_is_reviewed_to_its_state_and_cause(service_loss):
    r = review(load_run(service_loss))
    assert r.status == "error" and "lost the perception service" in r.reason
    assert r.failure is not None and r.failure.state == "compute" and r.failure.phase == "move"
    assert "perception" in r.failure.reason and "compute_skill.py" in r.failure.reason
    assert [(s.state, s.outcome) for s in r.timeline] == [("compute", "error")]
    assert any("lost the perception service" in e.text and e.level in ("WARN", "ERROR") for e in r.failure.events)
    assert r.failure.time == pytest.approx(r.sim_time)
    out = json.loads(json.dumps(r.to_dict()))
    assert out["failure"]["state"] == "compute" and out["status"] == "error"


def test_the_cli_names_the_lost_service(service_loss):
    shown = subprocess.run([sys.executable, "-m", "runtime.cli", "review", str(service_loss)], cwd=REPO,
                           capture_output=True, text=True, timeout=120)
    assert shown.returncode == 0, shown.stderr
    assert "error" in shown.stdout and "compute" in shown.stdout and "lost the perception service" in shown.stdout
