"""What happens when a process dies: a killed bridge ends the episode with a verdict naming the arm and
both arms halted, and its log is kept; a killed runtime makes the bridge hold its arm; a twin that exits
cleanly leaves nothing behind. Real processes, real Zenoh."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np
import psutil
import zenoh

from hw.franka.backend import FrankaBackend
from hw.franka.keys import BridgeKeys
from hw.franka.messages import ArmReport
from hw.franka.spec import BridgeSpec
from runtime.episode import run_episode
from tests.hw.franka.conftest import ROOT, franka_config
from transport.zenoh_config import client_config

MOVES = {"initial": "reach", "max_sim_time_s": 30, "states": {
    "reach": {"skill": "move", "params": {"speed": 0.2, "arms": {
        "left": {"tcp": {"xyz": [0.0, -0.25, 0.15], "rpy_deg": [180, 0, 0]}},
        "right": {"tcp": {"xyz": [0.0, 0.25, 0.15], "rpy_deg": [180, 0, 0]}}}},
        "transitions": {"succeeded": "home", "failed": "fail", "timed_out": "fail"}},
    "home": {"skill": "move", "params": {"speed": 0.2, "arms": {"left": {"named": "initial"}, "right": {"named": "initial"}}},
             "transitions": {"succeeded": "done", "failed": "fail", "timed_out": "fail"}}}}


def _twin_child() -> psutil.Process | None:
    for child in psutil.Process().children():
        if "hw.franka.serve" in " ".join(child.cmdline()):
            return child
    return None


def test_a_killed_bridge_ends_the_episode_naming_the_arm_and_libfranka_stays_out(tmp_path, monkeypatch):
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # where the backend makes the twin's folder
    cfg = franka_config(launch="twin", task=MOVES, recording={"enabled": False})
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    killed: list[float] = []

    def kill_when_moving() -> None:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            verdict = run_dir / "verdict.json"
            if verdict.exists() and json.loads(verdict.read_text()).get("current_state") == "reach":
                break
            time.sleep(0.05)
        time.sleep(0.5)  # the arms are on their way
        _twin_child().send_signal(signal.SIGKILL)
        killed.append(time.monotonic())

    killer = threading.Thread(target=kill_when_moving, daemon=True)
    killer.start()
    result = run_episode(cfg, tmp_path, run_dir=run_dir)
    ended = time.monotonic()
    v = result.verdict
    assert killed, "the episode ended before the bridge was killed: " + v.reason
    assert v.status == "error" and "lost the robot bridge of arm" in v.reason and "arms halted" in v.reason, v.reason
    assert v.failed_state in ("reach", "home")
    assert ended - killed[0] < 3.0
    assert "franky" not in sys.modules and "panda_py" not in sys.modules
    assert _twin_child() is None, "the twin outlived the episode"
    assert sorted(p.name for p in tmp_path.glob("biassemble-twin-*/*")) == ["spec.json", "twin.log"]  # kept


def test_a_twin_that_exits_cleanly_leaves_no_folder_behind(tmp_path, monkeypatch):
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    robot = FrankaBackend(BridgeSpec.of(franka_config(launch="twin")))
    robot.start()
    assert [p.name for p in tmp_path.glob("biassemble-twin-*/*")]
    robot.close()
    assert not list(tmp_path.glob("biassemble-twin-*")) and _twin_child() is None


def test_a_killed_runtime_makes_the_bridge_hold(twin, tmp_path):
    spec_path = tmp_path / "spec.json"
    spec_path.write_text(twin.spec.model_dump_json())
    script = (
        "import sys, numpy as np\n"
        "from hw.franka.backend import FrankaBackend\nfrom hw.franka.spec import BridgeSpec\n"
        "from hw.types import JointCommand\n"
        "robot = FrankaBackend(BridgeSpec.model_validate_json(open(sys.argv[1]).read())); robot.start()\n"
        "q0 = robot.read('left').q.copy(); print('streaming', flush=True)\n"
        "while True:\n"
        "    t = robot.time(); w = 2 * np.pi * 0.5\n"
        "    robot.command('left', JointCommand(q0 + np.r_[0.1 * np.sin(w * t), 0, 0, 0, 0, 0, 0],"
        " np.r_[0.1 * w * np.cos(w * t), 0, 0, 0, 0, 0, 0]))\n"
        "    robot.command('right', JointCommand(robot.read('right').q, np.zeros(7)))\n"
        "    robot.wait_tick()\n")
    runtime = subprocess.Popen([sys.executable, "-c", script, str(spec_path)], stdout=subprocess.PIPE,
                               env=dict(os.environ, PYTHONPATH=str(ROOT)), cwd=ROOT)
    reports: list[tuple[float, ArmReport]] = []
    keys = BridgeKeys(twin.spec.franka.prefix)
    with zenoh.open(client_config([twin.spec.endpoint("left")])) as session:
        sub = session.declare_subscriber(keys.state("left"), lambda s: reports.append(
            (time.monotonic(), ArmReport.decode(s.payload.to_bytes()))))
        try:
            assert runtime.stdout.readline().strip() == b"streaming"
            time.sleep(1.0)
            recent = time.monotonic() - 0.4  # (a bridge publishes a tick's state, and again as each set point lands)
            moving = [r for t, r in reports if t > recent]
            # streaming (a loaded machine may let a few set points expire) and moving
            assert sum(r.stale for r in moving) < len(moving) / 2 and max(abs(r.dq[0]) for r in moving) > 0.05
            runtime.send_signal(signal.SIGKILL)
            killed = time.monotonic()
            runtime.wait(10)
            time.sleep(0.6)
        finally:
            sub.undeclare()
            if runtime.poll() is None:
                runtime.kill()
    after = [(t, r) for t, r in reports if t > killed]
    first_stale = next(t for t, r in after if r.stale)
    # the timeout (0.05 s) plus what a loaded 2-core machine adds to delivering the state to this process
    assert first_stale - killed < 0.3, "the bridge did not hold within the timeout"
    settled = [r for t, r in after if t > killed + 0.3]
    assert settled and all(r.stale for r in settled)
    assert np.abs(settled[-1].q - settled[0].q).max() < 2e-3 and abs(settled[-1].dq[0]) < 0.01


def test_a_start_that_fails_closes_its_session_and_the_process_exits(tmp_path):
    """No bridge is running: start() fails naming the missing bridges, and closes the Zenoh session it
    opened (one left with its callbacks keeps a process from exiting, which once hung CI)."""
    cfg = franka_config(franka={"connect_timeout_s": 0.5})
    spec = tmp_path / "spec.json"
    spec.write_text(BridgeSpec.of(cfg).model_dump_json())
    script = ("import sys\nfrom hw.franka.backend import FrankaBackend\nfrom hw.franka.spec import BridgeSpec\n"
              f"robot = FrankaBackend(BridgeSpec.model_validate_json(open({str(spec)!r}).read()))\n"
              "try:\n    robot.start()\nexcept Exception as error:\n    print('start failed:', error)\n"
              "    assert robot._session.is_closed()\n")
    done = subprocess.run([sys.executable, "-c", script], cwd=ROOT, env=dict(os.environ, PYTHONPATH=str(ROOT)),
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "start failed:" in done.stdout and "bridge" in done.stdout, done.stdout
