"""How fast the runtime answers faults while a skill computes, and how steady its ticks are meanwhile.
Prints one JSON object.

- signal_to_exit_s: SIGTERM to `runtime run` while its skill computes (lockstep sim) -> the process has
  exited, verdict written (median of 3; includes the arms' halt through ruckig).
- service_loss_to_halt_s: SIGKILL of the perception service (`services.launch: auto`) while the skill
  computes -> the final verdict is on disk, arms halted (median of 3).
- tick_jitter_ms_p99 / _max: under the realtime clock on the sim, |tick start interval - period| while the
  skill computes, by kind of computation: `python` (pure Python, holding the interpreter lock between
  switches), `numpy` (array work), `sleep` (a blocking call). Recording off: the recording's camera
  renders on the control thread and would be counted as jitter.
Targets: <= 1.0 s, <= 1.0 s, <= 2 ms.

    .venv/bin/python benchmarks/faults.py
"""
from __future__ import annotations

import json
import os
import platform
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import psutil

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from runtime.config import load_config  # noqa: E402
from runtime.episode import run_episode  # noqa: E402
from tests.fixtures.compute_skill import compute_config  # noqa: E402

REPEATS = 3
COMPUTE_S = 4.0


def _start(config: Path, out: Path, *overrides: str) -> subprocess.Popen:
    args = [sys.executable, "-m", "runtime.cli", "run", str(config), "--out", str(out)]
    for o in overrides:
        args += ["--set", o]
    return subprocess.Popen(args, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def _verdict(out: Path) -> dict | None:
    for path in out.glob("*/verdict.json"):
        try:
            return json.loads(path.read_text())
        except json.JSONDecodeError:  # replaced while we read it
            return None
    return None


def _wait_computing(proc: subprocess.Popen, out: Path) -> None:
    """Until the provisional verdict says the compute state runs, then a second into the computation."""
    deadline = time.time() + 180
    while time.time() < deadline and proc.poll() is None:
        v = _verdict(out)
        if v and v["status"] == "running" and v.get("current_state") == "compute":
            time.sleep(1.0)
            return
        time.sleep(0.02)
    raise RuntimeError("the run never started computing")


def signal_to_exit(folder: Path) -> float:
    config = compute_config(folder, seconds=600)
    out = folder / f"sig{time.monotonic_ns()}"
    proc = _start(config, out)
    _wait_computing(proc, out)
    t0 = time.perf_counter()
    proc.send_signal(signal.SIGTERM)
    proc.wait(60)
    took = time.perf_counter() - t0
    assert _verdict(out)["status"] == "interrupted"
    return took


def service_loss_to_halt(folder: Path, k: int) -> float:
    config = compute_config(folder, seconds=600)
    out = folder / f"loss{k}"
    port = 47600 + 2 * k
    proc = _start(config, out, "services.launch=auto", f"services.prefix=bench_faults_{os.getpid()}_{k}",
                  f"services.perception.endpoint=tcp/127.0.0.1:{port}",
                  f"services.affordance.endpoint=tcp/127.0.0.1:{port + 1}")
    try:
        _wait_computing(proc, out)
        service = next(p for p in psutil.Process(proc.pid).children(recursive=True)
                       if "perception" in " ".join(p.cmdline()))
        t0 = time.perf_counter()
        service.kill()
        while (v := _verdict(out)) is None or v["status"] == "running":
            time.sleep(0.002)
        took = time.perf_counter() - t0
        assert "perception" in v["reason"], v["reason"]
        return took
    finally:
        proc.wait(60)


def tick_jitter_ms(folder: Path, work: str) -> tuple[float, float]:
    cfg = load_config(compute_config(folder, seconds=COMPUTE_S, work=work, clock="realtime"),
                      ["recording.enabled=false"])
    timing = run_episode(cfg, folder / f"jitter_{work}").timing
    period = 1.0 / cfg.controller.rate_hz
    # The ticks while the skill computed: those after its first step, until the one that ended it.
    gaps = np.asarray(timing.tick_wall_s[5:-2])
    jitter_ms = np.abs(gaps - period) * 1e3
    return float(np.percentile(jitter_ms, 99)), float(jitter_ms.max())


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        exits = [signal_to_exit(folder) for _ in range(REPEATS)]
        losses = [service_loss_to_halt(folder, k) for k in range(REPEATS)]
        jitter = {work: tick_jitter_ms(folder, work) for work in ("python", "numpy", "sleep")}
    print(json.dumps({
        "benchmark": "faults",
        "signal_to_exit_s": round(statistics.median(exits), 3),
        "signal_to_exit_s_all": [round(x, 3) for x in exits],
        "service_loss_to_halt_s": round(statistics.median(losses), 3),
        "service_loss_to_halt_s_all": [round(x, 3) for x in losses],
        "tick_jitter_ms_p99": round(max(p99 for p99, _ in jitter.values()), 3),
        "tick_jitter_ms_p99_by_work": {w: round(p99, 3) for w, (p99, _) in jitter.items()},
        "tick_jitter_ms_max_by_work": {w: round(mx, 3) for w, (_, mx) in jitter.items()},
        "targets": {"signal_to_exit_s": 1.0, "service_loss_to_halt_s": 1.0, "tick_jitter_ms_p99": 2.0},
        "conditions": {"config": "configs/move.yaml robot, one compute state (tests/fixtures/compute_skill.py)",
                       "compute_s": COMPUTE_S, "repeats": REPEATS, "rate_hz": 500,
                       "cpus": os.cpu_count(), "load_avg_1m": round(os.getloadavg()[0], 2),
                       "python": platform.python_version()},
    }))


if __name__ == "__main__":
    main()
