"""How long the oracle planner takes to score one piece's grasp candidates (skills/policies/oracle.py,
`grasp_candidates`, the pool of 3 x n_candidates it pairs from), on the first instance of each of a few
categories, piece_0 lying in its assembled orientation. Prints one JSON object: {"seconds": {category: s},
"cpu_seconds", "candidates": {category: n}, ...conditions: cores, the 1-minute load average before and
after}; the CPU time (this process's, the asset load included) moves less with the machine's load. A plan
scores both pieces (and again, relaxed, where none passes): about twice these. Usage:
  python benchmarks/oracle_grasps.py [--categories Statue ToyFigure Bowl Mug]"""
from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from models.planner import PlanningError  # noqa: E402
from objects.build import load_asset  # noqa: E402
from objects.spec import ObjectSpec  # noqa: E402
from skills.geometry import sample_surface  # noqa: E402
from skills.policies.oracle import PAIR_POOL, OraclePolicy, alignment_rotation, disassembly_direction  # noqa: E402


def score_one(category: str) -> tuple[float, int]:
    """(wall seconds, candidates kept) for piece_0 of `category`'s first instance, 20 cm from the
    robots' midline on the table, its alignment pose 25 cm up."""
    asset = load_asset(ObjectSpec(category=category, instance=1))
    oracle = OraclePolicy(truth=None, asset=asset, table_top_z=0.0)
    X_WP = np.eye(4)
    X_WP[:3, 3] = [0.0, -0.2, 0.05]
    direction = disassembly_direction(asset)
    alignment = np.eye(4)
    alignment[:3, :3] = alignment_rotation(direction, 1.0)
    alignment[2, 3] = 0.25
    other = sample_surface(asset.pieces[1].mesh(), 3000, np.random.default_rng(1))[0]
    start = time.perf_counter()
    motion = alignment[:3, :3] @ direction
    try:
        kept = len(oracle.grasp_candidates("left", asset.pieces[0].name, X_WP, alignment, motion, other,
                                           np.random.default_rng(0), keep=PAIR_POOL * oracle.params.n_candidates))
    except PlanningError:
        kept = 0
    return time.perf_counter() - start, kept


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--categories", nargs="+", default=["Statue", "ToyFigure", "Bowl", "Mug"])
    args = ap.parse_args()
    load_before = os.getloadavg()[0]
    results, cpu = {}, {}
    for category in args.categories:
        cpu_before = time.process_time()
        results[category] = score_one(category)
        cpu[category] = time.process_time() - cpu_before
    print(json.dumps({
        "seconds": {c: round(s, 2) for c, (s, _) in results.items()},
        "candidates": {c: n for c, (_, n) in results.items()},
        "cpu_seconds": {c: round(s, 2) for c, s in cpu.items()},
        "instance": 1, "piece": "piece_0",
        "machine": platform.processor() or platform.machine(), "cores": os.cpu_count(),
        "load_1min_before": load_before, "load_1min_after": os.getloadavg()[0]}))


if __name__ == "__main__":
    main()
