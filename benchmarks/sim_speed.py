"""Speed of the default run (`robot.yaml`, recording on) against the bare Drake plant.

1. Run the default episode in this process with recording on; capture every command it sends.
2. Replay those commands, tick by tick, into a fresh sim backend of the same scene and time only the
   plant's steps: the bare plant stepping the same scene under the same controller's set points.

Prints one JSON object: real_time_factor (sim time / loop wall time of the full run), bare_real_time_factor,
overhead (1 - real_time_factor / bare_real_time_factor), tick_us_median / tick_us_p99 (the controller tick
excluding the plant step: the skill's step, trajectories, commands, state read, recording), and where the
loop's time went: plant, skills (their perception, planning and IK), controller, recording.
`runtime_overhead` counts only what the runtime adds around the plant and the skills (controller and
recording). Usage: python benchmarks/sim_speed.py [--config robot.yaml] [--set k=v ...]"""
from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import runtime.episode as episode  # noqa: E402
from runtime.registry import make_backend  # noqa: E402
from runtime.config import load_config  # noqa: E402


class CommandCapture:
    """Forwards to the real backend, remembering per tick what was commanded."""

    def __init__(self, backend):
        self._backend = backend
        self.ticks: list[list[tuple]] = [[]]

    def __getattr__(self, name):
        return getattr(self._backend, name)

    def command(self, arm, cmd):
        self.ticks[-1].append(("command", arm, cmd))
        self._backend.command(arm, cmd)

    def gripper(self, arm, cmd):
        self.ticks[-1].append(("gripper", arm, cmd))
        self._backend.gripper(arm, cmd)

    def wait_tick(self):
        self._backend.wait_tick()
        self.ticks.append([])


def replay(cfg, pieces, ticks) -> tuple[float, float]:
    backend = make_backend(cfg, pieces)
    backend.start()
    stepping = 0.0
    try:
        for tick in ticks[:-1]:
            for kind, arm, cmd in tick:
                getattr(backend, kind)(arm, cmd)
            t0 = time.perf_counter()
            backend.wait_tick()
            stepping += time.perf_counter() - t0
        return backend.time(), stepping
    finally:
        backend.close()


def measure(cfg) -> dict:
    """One default run with recording, then the bare replay of its commands."""
    captured: list[CommandCapture] = []
    pieces_seen: list = []

    def capturing_backend(c, pieces=None):
        pieces_seen.append(pieces)
        captured.append(CommandCapture(make_backend(c, pieces)))
        return captured[-1]

    episode.make_backend = capturing_backend
    with tempfile.TemporaryDirectory() as out:
        result = episode.run_episode(cfg, Path(out))
    timing = result.timing
    sim_s = len(timing.plant_s) / cfg.controller.rate_hz
    bare_sim_s, bare_wall = replay(cfg, pieces_seen[0], captured[0].ticks)
    tick_us = (np.asarray(timing.skill_s) + np.asarray(timing.control_s) + np.asarray(timing.record_s)) * 1e6
    plant_s, skill_s = sum(timing.plant_s), sum(timing.skill_s)
    control_s, record_s = sum(timing.control_s), sum(timing.record_s)
    return {"rtf": sim_s / timing.loop_wall_s, "bare_rtf": bare_sim_s / bare_wall, "tick_us": tick_us,
            "control_us": np.asarray(timing.control_s) * 1e6, "status": result.verdict.status, "sim_s": sim_s,
            "wall": timing.loop_wall_s, "plant": plant_s, "skills": skill_s, "controller": control_s,
            "recording": record_s}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--config", default=str(ROOT / "robot.yaml"))
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    ap.add_argument("--repeats", type=int, default=3, help="runs; figures are medians (the machine is shared)")
    args = ap.parse_args()
    cfg = load_config(args.config, args.overrides)
    runs = [measure(cfg) for _ in range(args.repeats)]
    med = lambda key: float(np.median([r[key] for r in runs]))  # noqa: E731
    rtf, bare = med("rtf"), med("bare_rtf")
    tick_us = np.concatenate([r["tick_us"] for r in runs])
    control_us = np.concatenate([r["control_us"] for r in runs])
    runtime_s = med("controller") + med("recording")
    print(json.dumps({
        "real_time_factor": round(rtf, 3),
        "bare_real_time_factor": round(bare, 3),
        "overhead": round(1.0 - rtf / bare, 3),
        "runtime_overhead": round(runtime_s / (med("plant") + runtime_s), 3),
        "tick_us_median": round(float(np.median(tick_us)), 1),
        "tick_us_p99": round(float(np.percentile(tick_us, 99)), 1),
        "controller_us_median": round(float(np.median(control_us)), 1),
        "controller_us_p99": round(float(np.percentile(control_us, 99)), 1),
        "share_of_loop": {k: round(med(k) / med("wall"), 3) for k in ("plant", "skills", "controller", "recording")},
        "real_time_factor_runs": [round(r["rtf"], 3) for r in runs],
        "episode_status": [r["status"] for r in runs],
        "sim_time_s": round(med("sim_s"), 3),
        "loop_wall_s": round(med("wall"), 3),
        "conditions": {"config": str(Path(args.config).name), "overrides": args.overrides, "repeats": args.repeats,
                       "controller_hz": cfg.controller.rate_hz, "plant_dt": cfg.backend.sim.time_step,
                       "recording": cfg.recording.enabled, "camera_hz": cfg.recording.camera_hz,
                       "scene_hz": cfg.recording.scene_hz, "cpus": os.cpu_count(),
                       "machine": platform.processor() or platform.machine(),
                       "load_avg_1m": round(os.getloadavg()[0], 2)},
    }))


if __name__ == "__main__":
    main()
