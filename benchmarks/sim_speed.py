"""Speed of the default run (`robot.yaml`, recording on) against the bare Drake plant, and where the time goes.

1. Run the default episode in this process with recording on; capture every command it sends, and time
   each phase of the work (below).
2. Replay those commands, tick by tick, into a fresh sim backend of the same scene and time only the
   plant's steps: the bare plant stepping the same scene under the same controller's set points.

Prints one JSON object: real_time_factor (sim time / loop wall time of the full run), bare_real_time_factor,
overhead (1 - real_time_factor / bare_real_time_factor), the same two factors in CPU time (`*_cpu`: this
process's CPU seconds, less sensitive to other work on a shared machine), tick_us_median / tick_us_p99
(the controller tick excluding the plant step), and `phases_s` / `phase_share`: the loop's wall time by
phase, each counted once (a phase called inside another is taken out of the outer one):
  plant (the backend's step), controller (trajectories, commands, state read, fault checks),
  skills (the skills' own computation), perception (frame -> per-part clouds), registration (models onto
  clouds), planning (the policies' plans), ik (inverse kinematics), rendering_perception (frames the
  skills take), rendering_recording (the recording's camera images), recording (the rest of the scene log).
Usage: python benchmarks/sim_speed.py [--config robot.yaml] [--set k=v ...] [--repeats 3]"""
from __future__ import annotations

import argparse
import functools
import importlib
import json
import os
import platform
import sys
import tempfile
import threading
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import runtime.episode as episode  # noqa: E402
from runtime.config import load_config  # noqa: E402
from runtime.registry import make_backend  # noqa: E402

# What each phase times: "module:function" or "module:Class.method". Names a refactor removed are skipped
# (and listed in the output under `phases_missing`).
PHASES = {
    "rendering": ["hw.sim.backend:SimBackend.frame", "hw.sim.backend:SimBackend.colour_image"],
    "perception": ["runtime.services_link:Services.observe"],
    "registration": ["perception.registration:register", "perception.registration:register_near"],
    "planning": ["skills.policies.heuristic:HeuristicPolicy.plan", "skills.policies.oracle:OraclePolicy.plan",
                 "models.policy:LearnedPolicy.plan", "models.service:ServicePolicy.plan"],
    "ik": ["runtime.kinematics:Kinematics.solve_ik"],
    "recording": ["runtime.scene_log:SceneLogger.tick"],
}


# The loop whose time the phases split (what runs before it, such as the first render at start, is not
# counted).
LOOP = "runtime.loop:ControlLoop.run"


class PhaseClock:
    """Wall time per phase while the loop runs, each moment counted once: a phase called inside another (a
    render inside the scene log, IK inside a plan) is taken out of the outer one. One stack per thread."""

    def __init__(self) -> None:
        self.exclusive_s: dict[str, float] = defaultdict(float)
        self.inclusive_s: dict[str, float] = defaultdict(float)
        self.counting = False
        self._stacks = threading.local()
        self._lock = threading.Lock()

    def counting_during(self, fn):
        @functools.wraps(fn)
        def wrapper(*args, **kwargs):
            self.counting = True
            try:
                return fn(*args, **kwargs)
            finally:
                self.counting = False
        return wrapper

    def timed(self, phase: str, fn):
        @functools.wraps(fn)
        def wrapper(*args, **kwargs):
            stack = self._stack()
            stack.append(0.0)  # time spent in phases nested in this call
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                elapsed = time.perf_counter() - t0
                nested = stack.pop()
                if stack:
                    stack[-1] += elapsed
                if self.counting:
                    with self._lock:
                        self.exclusive_s[phase] += elapsed - nested
                        self.inclusive_s[phase] += elapsed
        return wrapper

    def _stack(self) -> list[float]:
        if not hasattr(self._stacks, "calls"):
            self._stacks.calls = []
        return self._stacks.calls

    def reset(self) -> None:
        self.exclusive_s.clear()
        self.inclusive_s.clear()


def instrument(clock: PhaseClock) -> list[str]:
    """Wrap every target of `PHASES` that exists, and the loop; returns the ones that do not exist."""
    missing = [] if _wrap(LOOP, clock.counting_during) else [LOOP]
    for phase, targets in PHASES.items():
        for target in targets:
            if not _wrap(target, functools.partial(clock.timed, phase)):
                missing.append(target)
    return missing


def _wrap(target: str, wrap) -> bool:
    """Replace `target` ("module:function" or "module:Class.method") by `wrap(target)`; False if absent."""
    module_name, _, attr_path = target.partition(":")
    try:
        module = importlib.import_module(module_name)
    except ImportError:
        return False
    owner_name, _, attr = attr_path.rpartition(".")
    owner = getattr(module, owner_name, None) if owner_name else module
    original = getattr(owner, attr, None) if owner is not None else None
    if original is None:
        return False
    wrapped = wrap(original)
    setattr(owner, attr, wrapped)
    if not owner_name:  # a function: also where it was imported by name (`from module import function`)
        for other in list(sys.modules.values()):
            if getattr(other, attr, None) is original:
                setattr(other, attr, wrapped)
    return True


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


def replay(cfg, pieces, ticks) -> tuple[float, float, float]:
    """(sim s, wall s, CPU s) of the bare plant stepping through the captured commands."""
    backend = make_backend(cfg, pieces)
    backend.start()
    wall = cpu = 0.0
    try:
        for tick in ticks[:-1]:
            for kind, arm, cmd in tick:
                getattr(backend, kind)(arm, cmd)
            t0, c0 = time.perf_counter(), time.process_time()
            backend.wait_tick()
            wall += time.perf_counter() - t0
            cpu += time.process_time() - c0
        return backend.time(), wall, cpu
    finally:
        backend.close()


def measure(cfg, clock: PhaseClock) -> dict:
    """One default run with recording, then the bare replay of its commands."""
    captured: list[CommandCapture] = []
    pieces_seen: list = []

    def capturing_backend(c, pieces=None):
        pieces_seen.append(pieces)
        captured.append(CommandCapture(make_backend(c, pieces)))
        return captured[-1]

    episode.make_backend = capturing_backend
    clock.reset()
    with tempfile.TemporaryDirectory() as out:
        cpu0 = time.process_time()
        result = episode.run_episode(cfg, Path(out))
        episode_cpu = time.process_time() - cpu0
    timing = result.timing
    sim_s = len(timing.plant_s) / cfg.controller.rate_hz
    bare_sim_s, bare_wall, bare_cpu = replay(cfg, pieces_seen[0], captured[0].ticks)
    tick_us = (np.asarray(timing.skill_s) + np.asarray(timing.control_s) + np.asarray(timing.record_s)) * 1e6
    return {"rtf": sim_s / timing.loop_wall_s, "bare_rtf": bare_sim_s / bare_wall,
            # the episode's CPU includes its set-up; the loop's share of it is its share of the wall time
            "rtf_cpu": sim_s / (episode_cpu * timing.loop_wall_s / result.verdict.wall_time),
            "bare_rtf_cpu": bare_sim_s / bare_cpu, "tick_us": tick_us,
            "control_us": np.asarray(timing.control_s) * 1e6, "status": result.verdict.status, "sim_s": sim_s,
            "wall": timing.loop_wall_s, "phases": phases(timing, clock), "load": os.getloadavg()[0]}


def phases(timing, clock: PhaseClock) -> dict[str, float]:
    """The loop's wall time by phase (see the module docstring); they add up to the loop's wall time."""
    ex, inc = clock.exclusive_s, clock.inclusive_s
    rendering_recording = inc["recording"] - ex["recording"]
    rendering_perception = ex["rendering"] - rendering_recording
    in_skills = ex["perception"] + ex["registration"] + ex["planning"] + ex["ik"] + rendering_perception
    plant, skills, control = sum(timing.plant_s), sum(timing.skill_s), sum(timing.control_s)
    return {"plant": plant, "controller": control, "skills": skills - in_skills,
            "perception": ex["perception"], "registration": ex["registration"], "planning": ex["planning"],
            "ik": ex["ik"], "rendering_perception": rendering_perception,
            "rendering_recording": rendering_recording, "recording": sum(timing.record_s) - rendering_recording,
            "loop_other": timing.loop_wall_s - plant - skills - control - sum(timing.record_s)}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--config", default=str(ROOT / "robot.yaml"))
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    ap.add_argument("--repeats", type=int, default=3, help="runs; figures are medians (the machine is shared)")
    args = ap.parse_args()
    cfg = load_config(args.config, args.overrides)
    clock = PhaseClock()
    missing = instrument(clock)
    runs = [measure(cfg, clock) for _ in range(args.repeats)]
    med = lambda key: float(np.median([r[key] for r in runs]))  # noqa: E731
    phase_s = {k: float(np.median([r["phases"][k] for r in runs])) for k in runs[0]["phases"]}
    rtf, bare, rtf_cpu, bare_cpu = med("rtf"), med("bare_rtf"), med("rtf_cpu"), med("bare_rtf_cpu")
    tick_us = np.concatenate([r["tick_us"] for r in runs])
    control_us = np.concatenate([r["control_us"] for r in runs])
    print(json.dumps({
        "real_time_factor": round(rtf, 3),
        "bare_real_time_factor": round(bare, 3),
        "overhead": round(1.0 - rtf / bare, 3),
        "real_time_factor_cpu": round(rtf_cpu, 3),
        "bare_real_time_factor_cpu": round(bare_cpu, 3),
        "overhead_cpu": round(1.0 - rtf_cpu / bare_cpu, 3),
        "tick_us_median": round(float(np.median(tick_us)), 1),
        "tick_us_p99": round(float(np.percentile(tick_us, 99)), 1),
        "controller_us_median": round(float(np.median(control_us)), 1),
        "controller_us_p99": round(float(np.percentile(control_us, 99)), 1),
        "phases_s": {k: round(v, 3) for k, v in phase_s.items()},
        "phase_share": {k: round(v / med("wall"), 3) for k, v in phase_s.items()},
        "real_time_factor_runs": [round(r["rtf"], 3) for r in runs],
        "bare_real_time_factor_runs": [round(r["bare_rtf"], 3) for r in runs],
        "episode_status": [r["status"] for r in runs],
        "sim_time_s": round(med("sim_s"), 3),
        "loop_wall_s": round(med("wall"), 3),
        "phases_missing": missing,
        "conditions": {"config": str(Path(args.config).name), "overrides": args.overrides, "repeats": args.repeats,
                       "controller_hz": cfg.controller.rate_hz, "plant_dt": cfg.backend.sim.time_step,
                       "recording": cfg.recording.enabled, "camera_hz": cfg.recording.camera_hz,
                       "camera_scale": cfg.recording.camera_scale, "scene_hz": cfg.recording.scene_hz,
                       "cpus": os.cpu_count(), "machine": platform.processor() or platform.machine(),
                       "load_avg_1m_runs": [round(r["load"], 2) for r in runs]},
    }))


if __name__ == "__main__":
    main()
