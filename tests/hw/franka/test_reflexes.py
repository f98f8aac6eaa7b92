"""A real reflex, end to end: franka-sim (its own cached venv) with `--enforce-comm-constraints
--enforce-motion-limits` serves the left arm's FCI (the right arm's enforces the motion limits only), one franky bridge process per arm drives it, and the
runtime runs an episode over Zenoh. The left bridge is stalled mid-motion (SIGSTOP: its libfranka thread
too, as a non-real-time kernel would): libfranka misses its cycles, the robot aborts with
`communication_constraints_violation`, the episode ends with a verdict naming the arm and the reflex,
nothing recovers by itself, and `runtime robot recover --arm left` brings the arm back."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import yaml

from hw.backend import ArmFault
from hw.franka.backend import FrankaBackend
from hw.franka.cli import ask
from hw.franka.spec import BridgeSpec
from hw.types import JointCommand
from runtime.episode import run_episode
from tests.hw.franka.conftest import ROOT, ArmBridges, _stop, _wait_for_line, emulator_venv, franka_config

REFLEX = "communication_constraints_violation"
Q0 = [0.0, 0.0, 0.0, -1.57, 0.0, 1.57, 0.785]  # where franka-sim starts its arm
STALL_S = 0.3  # 300 missed 1 kHz cycles; the robot aborts after 20
TASK = {"initial": "reach", "max_sim_time_s": 60, "states": {
    "reach": {"skill": "move", "params": {"speed": 0.15, "arms": {"left": {"named": "ready"}, "right": {"named": "ready"}}},
              "transitions": {"succeeded": "home", "failed": "fail", "timed_out": "fail"}},
    "home": {"skill": "move", "params": {"speed": 0.15, "arms": {"left": {"named": "initial"}, "right": {"named": "initial"}}},
             "transitions": {"succeeded": "done", "failed": "fail", "timed_out": "fail"}}}}


class FrankaSim:
    """One franka-sim server per arm, each on a loopback address of its own (the FCI's ports are fixed).
    The lost-cycle reflex is enforced for the arms in `strict` only: on a loaded 2-core machine a bridge
    without a real-time kernel can miss 20 cycles by itself, and only the stalled arm's must count."""

    def __init__(self, arms: list[str], folder: Path, strict: tuple[str, ...]) -> None:
        from tests.hw.franka import emulators

        venv = emulator_venv("franka-sim")
        env = dict(os.environ, FR3_MJCF=str(emulators.fr3_mjcf(venv)))
        self.procs: dict[str, subprocess.Popen] = {}
        self.hosts: dict[str, str] = {}
        base = f"127.78.{os.getpid() % 250 + 1}"
        for i, arm in enumerate(arms):
            self.hosts[arm] = f"{base}.{i + 1}"
            log = folder / f"franka-sim-{arm}.log"
            with open(log, "wb") as out:
                self.procs[arm] = subprocess.Popen(
                    [str(venv / "bin" / "python"), str(ROOT / "tests/hw/franka/franka_sim_server.py"),
                     "--host", self.hosts[arm], *([] if arm in strict else ["--no-comm-constraints"])],
                    stdout=out, stderr=subprocess.STDOUT, env=env, cwd=folder)
        try:
            for arm, proc in self.procs.items():
                _wait_for_line(proc, folder / f"franka-sim-{arm}.log", "ready", 120, f"franka-sim for arm '{arm}'")
        except BaseException:
            self.stop()
            raise

    def stop(self) -> None:
        for proc in self.procs.values():
            _stop(proc, 20)


@pytest.fixture(scope="module")
def rig(tmp_path_factory) -> Iterator[tuple[FrankaSim, ArmBridges, object]]:
    folder = tmp_path_factory.mktemp("franka-sim")
    arms = {"arms": [
        {"name": "left", "base": {"xyz": [0.0, -0.6, 0.0], "rpy_deg": [0, 0, 90]}, "q0": Q0},
        {"name": "right", "base": {"xyz": [0.0, 0.6, 0.0], "rpy_deg": [0, 0, -90]}, "q0": Q0}]}
    probe = franka_config(**arms)
    sim = FrankaSim(["left", "right"], folder, strict=("left",))
    try:
        cfg = franka_config(franka={
            "prefix": probe.backend.franka.prefix, "endpoints": probe.backend.franka.endpoints, "hosts": sim.hosts,
            "drivers": {"left": "franky", "right": "franky"}, "realtime": "ignore"},
            task=TASK, recording={"enabled": False}, **arms)
        bridges = ArmBridges(BridgeSpec.of(cfg), folder)
    except BaseException:
        sim.stop()
        raise
    try:
        yield sim, bridges, cfg
    finally:
        bridges.stop()
        sim.stop()


def _stall_when_moving(run_dir: Path, bridge: subprocess.Popen, stalled: list[float]) -> None:
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        verdict = run_dir / "verdict.json"
        try:
            if json.loads(verdict.read_text()).get("current_state") == "reach":
                break
        except (OSError, ValueError):
            pass
        time.sleep(0.05)
    time.sleep(0.5)  # the arms are on their way
    os.kill(bridge.pid, signal.SIGSTOP)
    stalled.append(time.monotonic())
    time.sleep(STALL_S)
    os.kill(bridge.pid, signal.SIGCONT)


def test_a_stalled_bridge_is_a_reflex_that_ends_the_episode_and_only_recover_clears(rig, tmp_path):
    sim, bridges, cfg = rig
    spec = bridges.spec
    assert ask(spec, "left", "info")["faults"] == [], "the arm faulted before the stall"
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    stalled: list[float] = []
    injector = threading.Thread(target=_stall_when_moving, args=(run_dir, bridges.procs["left"], stalled), daemon=True)
    injector.start()
    result = run_episode(cfg, tmp_path, run_dir=run_dir)
    ended = time.monotonic()
    injector.join(5)
    v = result.verdict
    assert stalled, "the episode ended before the stall: " + v.reason
    assert v.status in ("error", "failed"), v.reason
    assert "arm 'left' faulted" in v.reason and REFLEX in v.reason, v.reason
    assert "runtime robot recover" in v.reason and v.failed_state in ("reach", "home")
    assert ended - stalled[0] < STALL_S + 3.0, "the episode did not end soon after the reflex"
    assert "franky" not in sys.modules, "the runtime imported libfranka"

    # nothing recovers by itself: the fault is still latched a second later, and a new episode refuses to start
    time.sleep(1.0)
    info = ask(spec, "left", "info")
    assert REFLEX in info["faults"], info
    assert ask(spec, "right", "info")["faults"] == [], "the other arm faulted too"
    robot = FrankaBackend(spec)
    with pytest.raises(ArmFault, match=f"arms faulted before the episode: left: .*{REFLEX}"):
        robot.start()
    robot.close()

    # the operator's command: the real CLI, on the run's own resolved config
    config = run_dir / "config.yaml"
    assert yaml.safe_load(config.read_text())["backend"]["franka"]["hosts"] == sim.hosts
    done = subprocess.run([str(Path(sys.executable).parent / "runtime"), "robot", "recover", str(config), "--arm", "left"],
                          capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert done.returncode == 0, done.stdout + done.stderr
    assert f"arm 'left' recovered ({REFLEX} cleared" in done.stdout
    info = ask(spec, "left", "info")
    assert info["faults"] == [] and info["mode"] in ("Move", "Idle"), info

    # and the arm is back: it starts, takes set points and tracks them (joint 1: no gravity on it, and stiff
    # enough that the model's joint friction leaves no visible offset)
    robot = FrankaBackend(spec)
    robot.start()
    try:
        q = {arm: robot.read(arm).q.copy() for arm in robot.arms}
        goal = q["left"] + np.r_[0.05, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        t_end = robot.time() + 1.0
        while robot.time() < t_end:
            s = min(1.0, 1.0 - (t_end - robot.time()) / 0.5)  # 0.5 s ramp, then hold
            robot.command("left", JointCommand(q["left"] + max(s, 0.0) * (goal - q["left"]), np.zeros(7)))
            robot.command("right", JointCommand(q["right"], np.zeros(7)))
            robot.wait_tick()
        assert np.abs(robot.read("left").q - goal).max() < 0.01, robot.read("left").q - goal
        assert not robot.health("left").stale
    finally:
        robot.close()
