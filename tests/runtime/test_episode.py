"""`runtime run` end to end on the Drake sim: real episodes (the motion-only `configs/move.yaml` and the
default assembly task of `robot.yaml`), readable recordings with the expected entities, commanded motions
within the datasheet limits, and a verdict even when a run fails or is interrupted."""
from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from hw.panda import limits as panda
from runtime.recording_reader import entities, load_chunks, scalars, texts

pytestmark = pytest.mark.slow


def run_cli(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "runtime.cli", *args], capture_output=True, text=True, timeout=timeout)


def only_run_dir(out: Path) -> Path:
    dirs = [d for d in out.iterdir() if d.is_dir()]
    assert len(dirs) == 1, dirs
    return dirs[0]


MOVE_YAML = Path(__file__).resolve().parents[2] / "configs" / "move.yaml"


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs")
    r = run_cli("run", str(MOVE_YAML), "--out", str(out))
    return r, only_run_dir(out)


def test_default_run_succeeds(default_run):
    r, run_dir = default_run
    assert r.returncode == 0, r.stdout + r.stderr
    verdict = json.loads((run_dir / "verdict.json").read_text())
    assert verdict["status"] == "succeeded" and verdict["failed_state"] is None
    assert verdict["sim_time"] > 1.0 and verdict["wall_time"] > 0
    assert [t["state"] for t in verdict["transitions"]][0] == "ready"


def test_recording_holds_the_episode(default_run):
    _, run_dir = default_run
    chunks = load_chunks(run_dir / "recording.rrd")
    ents = entities(chunks)
    for arm in ("left", "right"):
        for sig in ("q/measured", "q/commanded", "dq/measured", "dq/commanded", "gripper_width"):
            assert f"/joints/{arm}/{sig}" in ents
        assert any(e.startswith(f"/world/robots/{arm}/") for e in ents)
    assert "/world/table" in ents
    assert "/world/cameras/overhead/rgb" in ents and "/world/cameras/overhead/depth" in ents
    assert "/task/state" in ents and "/task/transitions" in ents
    states = texts(chunks, "/task/state")
    assert states[0] == "enter ready" and "enter home" in states
    steps, t, q = scalars(chunks, "/joints/left/q/measured")
    assert q.shape[1] == 7 and len(steps) > 500
    assert np.all(np.diff(steps) == 1), "one joint sample per controller tick, none lost"


def test_commanded_motion_respects_datasheet_limits(default_run):
    """Differentiate the recorded set points: velocity, acceleration and jerk within the Panda datasheet."""
    _, run_dir = default_run
    chunks = load_chunks(run_dir / "recording.rrd")
    dt = 1.0 / 500
    moved = False
    for arm in ("left", "right"):
        _, _, q = scalars(chunks, f"/joints/{arm}/q/commanded")
        _, _, dq = scalars(chunks, f"/joints/{arm}/dq/commanded")
        assert np.all(q >= panda.Q_MIN) and np.all(q <= panda.Q_MAX)
        assert np.all(np.abs(dq) <= panda.DQ_MAX * (1 + 1e-9))
        v = np.diff(q, axis=0) / dt
        a = np.diff(dq, axis=0) / dt
        j = np.diff(a, axis=0) / dt
        assert np.all(np.abs(v) <= panda.DQ_MAX * (1 + 1e-6))
        assert np.all(np.abs(a) <= panda.DDQ_MAX * (1 + 1e-3))
        assert np.all(np.abs(j) <= panda.DDDQ_MAX * 1.01)
        moved |= np.abs(v).max() > 0.1
    assert moved, "the default task must actually move the arms"


def test_failed_state_is_named(tmp_path):
    r = run_cli("run", str(MOVE_YAML), "--out", str(tmp_path),
                "--set", "task.states.reach.params.arms.left.tcp.xyz=[0.0, 1.5, 0.3]")
    assert r.returncode == 1
    verdict = json.loads((only_run_dir(tmp_path) / "verdict.json").read_text())
    assert verdict["status"] == "failed" and verdict["failed_state"] == "reach"
    assert "IK" in verdict["reason"]


def test_interrupted_run_leaves_recording_and_verdict(tmp_path):
    proc = subprocess.Popen([sys.executable, "-m", "runtime.cli", "run", str(MOVE_YAML), "--out", str(tmp_path),
                             "--set", "task.max_sim_time_s=600", "--set", "task.states.home.timeout_s=600",
                             "--set", "task.states.home.params.speed=0.01"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while time.time() < deadline:
        runs = [d for d in tmp_path.iterdir() if d.is_dir()]
        if runs and (runs[0] / "recording.rrd").exists() and (runs[0] / "recording.rrd").stat().st_size > 100_000:
            break
        time.sleep(0.2)
    time.sleep(1.0)
    assert proc.poll() is None, "the run must still be going when interrupted"
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, out + err
    run_dir = only_run_dir(tmp_path)
    verdict = json.loads((run_dir / "verdict.json").read_text())
    assert verdict["status"] == "interrupted"
    chunks = load_chunks(run_dir / "recording.rrd")
    assert "/task/verdict" in entities(chunks)
    _, _, dq = scalars(chunks, "/joints/left/dq/commanded")
    assert np.abs(dq[-1]).max() < 1e-6, "an interrupt brings the arms to rest"


def test_the_default_robot_yaml_runs_a_whole_assembly_episode(tmp_path, robot_yaml):
    """`runtime run robot.yaml` as shipped: a full pick/align/assemble episode on a fractured object that
    ends in a verdict with the assembly metrics (whether it assembles is the evaluation's business)."""
    r = run_cli("run", str(robot_yaml), "--out", str(tmp_path), timeout=600)
    run_dir = only_run_dir(tmp_path)
    verdict = json.loads((run_dir / "verdict.json").read_text())
    assert verdict["status"] in ("succeeded", "failed"), verdict["reason"]
    assert r.returncode == (0 if verdict["status"] == "succeeded" else 1)
    assert verdict["delta_p_m"] is not None and verdict["delta_q_deg"] is not None
    assert isinstance(verdict["success_paper"], bool) and isinstance(verdict["success_strict"], bool)
    assert verdict["transitions"] and verdict["transitions"][0]["state"] == "pick"
    ents = entities(load_chunks(run_dir / "recording.rrd"))
    assert {"/world/objects/piece_0/mesh", "/world/objects/piece_1/mesh", "/task/phase/pick"} <= ents
    assert any(e.startswith("/world/plan/") for e in ents), "the plan is drawn in 3D"


def test_robot_yaml_with_the_learned_pick_plans_from_the_shipped_checkpoint(tmp_path, robot_yaml):
    """`--set task.states.pick.impl=learned` on a fresh clone: the plan comes from the networks in
    models/weights/ with no other setting (the first seconds of the episode; how well it assembles is
    the evaluation's business)."""
    run_cli("run", str(robot_yaml), "--out", str(tmp_path), "--set", "task.states.pick.impl=learned",
            "--set", "task.max_sim_time_s=3", timeout=600)
    run_dir = only_run_dir(tmp_path)
    verdict = json.loads((run_dir / "verdict.json").read_text())
    assert verdict["status"] == "failed" and "max_sim_time_s" in verdict["reason"], verdict["reason"]
    events = texts(load_chunks(run_dir / "recording.rrd"), "/task/events")
    assert any(e.startswith("pick: plan from 'learned'") for e in events), events[:10]
