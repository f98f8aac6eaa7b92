"""Speed of `Kinematics.solve_ik` against the implementation before it was made fast, on the same targets.

Targets come in two kinds, from seeds near the ready pose (both arms of `robot.yaml`, its joint limits,
the config's IK tolerances): `reachable`, the TCP pose of random joints near the seed; `perturbed`, such a
pose moved 10-60 cm and turned up to 180 degrees (like the candidate poses the skills try; many are out
of reach). Each target is solved by both implementations, in alternating order (the machine is shared).

Prints one JSON object: per implementation and per outcome of the baseline (`solved`, `unsolved`; with
--no-baseline, of the current implementation), the time per call (median, p90, total, in ms); the
speed-up of the total; how many answers differ (a solution against None, or two solutions more than
1e-9 rad apart) and the largest joint difference; how many targets the reach bound rejected without
iterating. Usage:
python benchmarks/kinematics.py [--targets 300] [--seed 0] [--no-baseline]"""
from __future__ import annotations

import argparse
import importlib.util
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from hw.panda import limits  # noqa: E402
from runtime.config import load_config  # noqa: E402
from runtime.kinematics import Kinematics  # noqa: E402

BASELINE_COMMIT = "17e434b"  # runtime/kinematics.py before the numpy chain, the reach bound and the stall test
SAME_ANSWER_RAD = 1e-9


def load_baseline() -> type:
    """The baseline `Kinematics` class, read from git history."""
    source = subprocess.run(["git", "-C", str(ROOT), "show", f"{BASELINE_COMMIT}:runtime/kinematics.py"],
                            check=True, capture_output=True, text=True).stdout
    with tempfile.NamedTemporaryFile("w", suffix=".py", delete=False) as f:
        f.write(source)
    spec = importlib.util.spec_from_file_location("kinematics_baseline", f.name)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    os.unlink(f.name)
    return module.Kinematics


def rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues' formula."""
    x, y, z = axis / np.linalg.norm(axis)
    K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def make_targets(kin: Kinematics, q_min: np.ndarray, q_max: np.ndarray, count: int, seed: int) -> list[dict]:
    rng = np.random.default_rng(seed)
    targets = []
    for i in range(count):
        arm = kin.arms[i % len(kin.arms)]
        q_seed = np.clip(limits.Q_READY + rng.normal(0.0, 0.3, 7), q_min, q_max)
        X = kin.tcp_pose(arm, np.clip(q_seed + rng.normal(0.0, 0.6, 7), q_min, q_max))
        kind = "reachable" if i % 2 == 0 else "perturbed"
        if kind == "perturbed":
            direction = rng.normal(size=3)
            X[:3, 3] += rng.uniform(0.1, 0.6) * direction / np.linalg.norm(direction)
            X[:3, :3] = rotation(rng.normal(size=3), rng.uniform(0.0, np.pi)) @ X[:3, :3]
        targets.append({"arm": arm, "X": X, "seed": q_seed, "kind": kind})
    return targets


def timed_solve(kin, target: dict, pos_tol: float, rot_tol: float) -> tuple[np.ndarray | None, float]:
    t0 = time.perf_counter()
    q = kin.solve_ik(target["arm"], target["X"], target["seed"], pos_tol, rot_tol)
    return q, (time.perf_counter() - t0) * 1e3


def summary_ms(times: list[float]) -> dict:
    if not times:
        return {"calls": 0}
    return {"calls": len(times), "median_ms": round(float(np.median(times)), 2),
            "p90_ms": round(float(np.percentile(times, 90)), 2), "total_ms": round(float(np.sum(times)), 1)}


def solve_all(kin: Kinematics, baseline, targets: list[dict], pos_tol: float, rot_tol: float) -> dict:
    """Solve every target with both implementations (or the current one alone where `baseline` is None):
    the times per implementation and outcome, and how the answers differ."""
    times: dict[str, dict[str, list[float]]] = {"after": {}, "before": {}}
    differ = {"solution_vs_none": 0, "other_solution": 0}
    max_diff_rad = 0.0
    for i, target in enumerate(targets):
        runs = [("after", kin)] if baseline is None else [("after", kin), ("before", baseline)]
        results = {name: timed_solve(impl, target, pos_tol, rot_tol) for name, impl in runs[:: 1 if i % 2 else -1]}
        reference = results["before" if baseline is not None else "after"][0]
        outcome = "solved" if reference is not None else "unsolved"
        for name, (_, ms) in results.items():
            times[name].setdefault(outcome, []).append(ms)
        if baseline is None:
            continue
        q_after = results["after"][0]
        if (reference is None) != (q_after is None):
            differ["solution_vs_none"] += 1
        elif reference is not None:
            diff = float(np.abs(reference - q_after).max())
            differ["other_solution"] += diff > SAME_ANSWER_RAD
            max_diff_rad = max(max_diff_rad, diff)
    return {"times": times, "differ": differ, "max_diff_rad": max_diff_rad}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--targets", type=int, default=300)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-baseline", action="store_true", help="time the current implementation only")
    args = ap.parse_args()
    cfg = load_config(str(ROOT / "robot.yaml"))
    q_min, q_max = cfg.limits.q_min(), cfg.limits.q_max()
    pos_tol, rot_tol = cfg.controller.ik_position_tol_m, np.radians(cfg.controller.ik_orientation_tol_deg)
    kin = Kinematics(cfg.arms, q_min, q_max)
    baseline = None if args.no_baseline else load_baseline()(cfg.arms, q_min, q_max)
    targets = make_targets(kin, q_min, q_max, args.targets, args.seed)
    rejected = sum(kin._reach[t["arm"]].excludes(t["X"], pos_tol, rot_tol) for t in targets)
    solved = solve_all(kin, baseline, targets, pos_tol, rot_tol)

    times = solved["times"]
    out = {name: {outcome: summary_ms(ts) for outcome, ts in sorted(by.items())} for name, by in times.items() if by}
    if baseline is not None:
        total = {name: sum(sum(ts) for ts in by.values()) for name, by in times.items()}
        out["speedup_total"] = round(total["before"] / total["after"], 2)
        out["differing_answers"] = {"total": sum(solved["differ"].values()), **solved["differ"]}
        out["max_joint_diff_rad"] = solved["max_diff_rad"]
    out["rejected_without_iterating"] = rejected
    out["conditions"] = {"targets": args.targets, "kinds": {"reachable": (args.targets + 1) // 2,
                                                            "perturbed": args.targets // 2},
                         "seed": args.seed, "baseline_commit": BASELINE_COMMIT, "pos_tol_m": pos_tol,
                         "rot_tol_deg": round(float(np.degrees(rot_tol)), 3), "cpus": os.cpu_count(),
                         "machine": platform.processor() or platform.machine(),
                         "load_avg_1m": round(os.getloadavg()[0], 2)}
    print(json.dumps(out))


if __name__ == "__main__":
    main()
