"""The control loop (runtime/loop.py) on the Drake sim: it keeps ticking while a skill computes, cancels a
computation that outlives its state, answers signals and a lost service within a second whatever the skill
is doing, always leaves a verdict (a provisional one even under SIGKILL), and in lockstep gives the same
episode twice, bit for bit."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import psutil
import pytest

from hw.realtime_priority import fifo_allowed
from runtime.config import load_config
from runtime.episode import run_episode
from runtime.recording_reader import load_chunks, scalars
from skills.base import Result, Run
from tests.fixtures.compute_skill import MOVE_YAML, Compute, compute_config

pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parents[2]


def start_run(config: Path, out: Path, *overrides: str) -> subprocess.Popen:
    args = [sys.executable, "-m", "runtime.cli", "run", str(config), "--out", str(out)]
    for o in overrides:
        args += ["--set", o]
    return subprocess.Popen(args, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def read_verdict(out: Path) -> dict | None:
    for d in out.iterdir() if out.exists() else []:
        path = d / "verdict.json"
        if path.exists():
            return json.loads(path.read_text())
    return None


def wait_for_state(proc: subprocess.Popen, out: Path, state: str, timeout_s: float = 120.0) -> dict:
    """Wait until the provisional verdict says the task is in `state`."""
    deadline = time.time() + timeout_s
    while time.time() < deadline:
        assert proc.poll() is None, proc.communicate()
        v = read_verdict(out)
        if v and v["status"] == "running" and v["current_state"] == state:
            return v
        time.sleep(0.05)
    raise AssertionError(f"the run never reached state {state}")


def wait_exit(proc: subprocess.Popen, timeout_s: float = 60.0) -> float:
    """Seconds until the process exits."""
    t0 = time.perf_counter()
    proc.communicate(timeout=timeout_s)
    return time.perf_counter() - t0


# --- the loop keeps its period while a skill computes ----------------------------------------------------
def test_realtime_loop_keeps_ticking_and_sending_set_points_while_a_skill_computes(tmp_path):
    """The skill sleeps 5 s between two ticks; the loop goes on ticking at its rate beside it (on a busy
    machine a tick may overrun: the rate itself is `benchmarks/faults.py`'s business)."""
    cfg = load_config(compute_config(tmp_path, seconds=5.0, clock="realtime"), ["recording.enabled=false"])
    result = run_episode(cfg, tmp_path / "runs")
    v, timing = result.verdict, result.timing
    assert v.status == "succeeded", v.reason
    period = 1.0 / cfg.controller.rate_hz
    assert timing.waits * period >= 0.4 * 5.0, "ticks while the skill computed"
    assert timing.setpoints_sent == 2 * v.steps, "both arms got a set point every tick"
    assert v.sim_time == pytest.approx(v.steps * period)
    gaps = np.asarray(timing.tick_wall_s[5:])  # after the first ticks' one-off costs
    assert np.median(gaps) >= 0.95 * period, "paced by the wall clock, never faster"
    assert gaps.max() < 0.25, "no tick waited for the computation"
    assert v.sim_time <= v.wall_time


def test_lockstep_pauses_the_plant_but_the_loop_keeps_waking(tmp_path):
    cfg = load_config(compute_config(tmp_path, seconds=2.0, clock="lockstep"))
    result = run_episode(cfg, tmp_path / "runs")
    v = result.verdict
    assert v.status == "succeeded", v.reason
    assert v.sim_time < 0.1, "the sim's clock stood still while the skill computed"
    # It wakes every period (2 ms); a busy machine oversleeps, but never so much that a stop would wait.
    assert result.timing.waits >= 2.0 / 0.05, "the loop kept waking while the skill computed"


@pytest.mark.parametrize("clock", ["realtime", "lockstep"])
def test_a_computation_past_its_limit_is_cancelled_and_named(tmp_path, clock):
    """Real time: the state's timeout_s counts the computation; lockstep: task.compute_timeout_s of wall time."""
    path = compute_config(tmp_path, seconds=60.0, work="python", clock=clock, timeout_s=1.0)
    cfg = load_config(path, ["task.compute_timeout_s=1.0"] if clock == "lockstep" else [])
    t0 = time.perf_counter()
    v = run_episode(cfg, tmp_path / "runs").verdict
    assert time.perf_counter() - t0 < 30
    assert v.status == "failed" and v.failed_state == "compute"
    assert v.transitions[-1]["outcome"] == "timed_out"
    assert "compute_skill.py:compute" in v.reason, v.reason


# --- signals, SIGKILL and lost services ----------------------------------------------------------------
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_during_a_computation_ends_the_run_within_a_second(tmp_path, sig):
    out = tmp_path / "runs"
    proc = start_run(compute_config(tmp_path, seconds=120.0), out)
    wait_for_state(proc, out, "compute")
    time.sleep(1.0)  # into the computation
    proc.send_signal(sig)
    took_s = wait_exit(proc)
    assert took_s < 2.0, f"exit took {took_s:.2f} s (1 s plus the halt)"
    assert proc.returncode == 130
    v = read_verdict(out)
    assert v["status"] == "interrupted" and v["failed_state"] == "compute"
    assert sig.name in v["reason"] and "compute_skill.py" in v["reason"], v["reason"]


def test_two_sigints_during_motion_still_leave_a_verdict(tmp_path):
    out = tmp_path / "runs"
    proc = start_run(MOVE_YAML, out)
    wait_for_state(proc, out, "reach")
    time.sleep(0.3)
    proc.send_signal(signal.SIGINT)
    time.sleep(0.15)
    proc.send_signal(signal.SIGINT)
    wait_exit(proc)
    assert proc.returncode == 130
    v = read_verdict(out)
    # in `reach`, or in `grasp` when a loaded machine saw `reach` late: a motion either way
    assert v["status"] == "interrupted" and v["failed_state"] in ("reach", "grasp")


def test_sigkill_leaves_the_provisional_verdict(tmp_path):
    out = tmp_path / "runs"
    proc = start_run(compute_config(tmp_path, seconds=120.0), out)
    wait_for_state(proc, out, "compute")
    proc.kill()
    proc.communicate(timeout=30)
    v = read_verdict(out)
    assert v["status"] == "running" and v["current_state"] == "compute"


def test_a_service_lost_during_a_computation_ends_the_episode_within_a_second(tmp_path):
    out = tmp_path / "runs"
    proc = start_run(compute_config(tmp_path, seconds=120.0), out, "services.launch=auto",
                     "services.perception.endpoint=tcp/127.0.0.1:47461",
                     "services.affordance.endpoint=tcp/127.0.0.1:47462", "services.prefix=test_loop_loss")
    wait_for_state(proc, out, "compute")
    time.sleep(1.0)
    perception = [p for p in psutil.Process(proc.pid).children(recursive=True)
                  if "perception" in " ".join(p.cmdline())]
    assert perception, "services.launch=auto starts the perception service"
    t0 = time.perf_counter()
    perception[0].kill()
    while (v := read_verdict(out))["status"] == "running":
        assert time.perf_counter() - t0 < 10, "the loss must end the episode"
        time.sleep(0.01)
    took_s = time.perf_counter() - t0
    wait_exit(proc)
    assert took_s < 1.5, f"the episode ended {took_s:.2f} s after the service died"
    assert v["status"] == "error" and "perception" in v["reason"] and "compute_skill.py" in v["reason"]


# --- lockstep determinism ----------------------------------------------------------------------------
def test_lockstep_gives_the_same_episode_twice(tmp_path):
    cfg = load_config(MOVE_YAML)
    runs = [run_episode(cfg, tmp_path / f"run{i}") for i in range(2)]
    a, b = (r.verdict for r in runs)
    assert a.status == b.status == "succeeded"
    assert (a.sim_time, a.steps, a.transitions) == (b.sim_time, b.steps, b.transitions)
    traces = [load_chunks(r.rrd) for r in runs]
    for arm in cfg.arm_names:
        for signal_name in ("q/measured", "q/commanded", "dq/measured"):
            sa, _, qa = scalars(traces[0], f"/joints/{arm}/{signal_name}")
            sb, _, qb = scalars(traces[1], f"/joints/{arm}/{signal_name}")
            assert np.array_equal(sa, sb) and np.array_equal(qa, qb), f"{arm} {signal_name} differ"


# --- real-time scheduling ---------------------------------------------------------------------------------
class PolicyProbe(Compute):
    """Instead of computing, notes the scheduling policy of its own thread and of the loop's (the main)."""

    impl = "policy_probe"
    seen: dict[str, int] = {}

    def run(self) -> Run:
        yield
        PolicyProbe.seen = {"skill": os.sched_getscheduler(0),
                            "loop": os.sched_getscheduler(threading.main_thread().native_id)}
        yield
        return Result.ok("noted")


@pytest.mark.skipif(not fifo_allowed(), reason="this user may not use SCHED_FIFO (no rtprio limit)")
@pytest.mark.parametrize("clock, loop_policy", [("realtime", "SCHED_FIFO"), ("lockstep", "SCHED_OTHER")])
def test_only_the_realtime_loop_runs_fifo_and_never_the_skill(tmp_path, clock, loop_policy):
    config = compute_config(tmp_path, seconds=0.0, clock=clock)
    cfg = load_config(config, ["recording.enabled=false", f"task.states.compute.impl={__name__}:PolicyProbe"])
    assert threading.current_thread() is threading.main_thread()
    verdict = run_episode(cfg, tmp_path / "runs").verdict
    assert verdict.status == "succeeded", verdict.reason
    assert PolicyProbe.seen == {"skill": os.SCHED_OTHER, "loop": getattr(os, loop_policy)}
    assert os.sched_getscheduler(0) == os.SCHED_OTHER, "the policy is restored after the run"
