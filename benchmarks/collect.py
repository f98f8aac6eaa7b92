"""Collection throughput on this machine: full episodes of robot.yaml's task (recording off), the same
seeds three times: local processes (`--workers`, default 2), then one private loopback Ray instance
(2 CPUs) with 1 and with 2 tasks at a time. Prints one JSON object: {"episodes_per_hour",
"positives_per_hour" (local path), "ray_speedup" (2 Ray workers against 1), "same_records_on_all_paths"
(meaningful only with "code_unchanged_during_run"), ...conditions}. With few episodes positives_per_hour
is coarse (the heuristic assembles ~1 in 13). Object assets are built before the clock starts. Usage:
  python benchmarks/collect.py [--episodes 4] [--workers 2] [--seed-start 1000] [--set PATH=VALUE ...]"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import platform
import tempfile
from pathlib import Path

from runtime.collect.collector import CollectStats, collect
from runtime.collect.specs import collection_specs

ROOT = Path(__file__).resolve().parents[1]
INSTANCES = 10


def _figures(s: CollectStats) -> dict:
    return {"episodes": s.episodes, "recorded": s.recorded, "positives": s.positives, "wall_s": round(s.wall_s, 1),
            "episodes_per_hour": round(s.episodes_per_hour, 1), "positives_per_hour": round(s.positives_per_hour, 1)}


def _code_digest() -> str:
    """Of every source file the episodes run: a working tree shared with others can change under a run."""
    h = hashlib.sha256()
    for package in ("runtime", "skills", "perception", "models", "hw", "objects", "transport"):
        for path in sorted((ROOT / package).rglob("*.py")):
            h.update(path.read_bytes())
    return h.hexdigest()[:12]


def _outcomes(folder: Path) -> dict[int, str]:
    """seed -> what the episode left: its record's arrays' digest and label, or why there is none."""
    from runtime.collect.folder import CollectionFolder

    found = CollectionFolder(folder)
    out = {a["seed"]: f"no record: {a['reason']}" for a in found.attempts()}
    for entry in found.store.entries():
        digest = hashlib.sha256((folder / entry["file"]).read_bytes()).hexdigest()[:12]
        out[entry["meta"]["seed"]] = f"{digest} {entry['success']} {entry['failure_phase']}"
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--episodes", type=int, default=4)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed-start", type=int, default=1000)
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    args = ap.parse_args()
    import ray

    from objects import ObjectSpec, load_asset

    for spec in collection_specs(range(args.seed_start, args.seed_start + args.episodes), INSTANCES):
        load_asset(ObjectSpec(category=spec.category, instance=spec.instance))
    code_before = _code_digest()
    run = {"config": str(ROOT / "robot.yaml"), "overrides": args.overrides, "episodes": args.episodes,
           "seed_start": args.seed_start, "instances_per_category": INSTANCES, "progress": False}
    with tempfile.TemporaryDirectory() as out:
        local = collect(out=Path(out) / "local", workers=args.workers, **run)
        ray.init(num_cpus=2, include_dashboard=False, _node_ip_address="127.0.0.1", log_to_driver=False)
        try:
            on_ray = {w: collect(out=Path(out) / f"ray{w}", workers=w, ray_address="local", **run) for w in (1, 2)}
        finally:
            ray.shutdown()
        outcomes = {name: _outcomes(Path(out) / name) for name in ("local", "ray1", "ray2")}
    differ = {seed: {name: o.get(seed) for name, o in outcomes.items()}
              for seed in sorted(set().union(*outcomes.values()))
              if len({o.get(seed) for o in outcomes.values()}) > 1}
    print(json.dumps({
        "episodes_per_hour": round(local.episodes_per_hour, 1),
        "positives_per_hour": round(local.positives_per_hour, 1),
        "ray_speedup": round(on_ray[2].episodes_per_hour / on_ray[1].episodes_per_hour, 2),
        "local": {"workers": args.workers, **_figures(local)},
        "ray_1_worker": _figures(on_ray[1]), "ray_2_workers": _figures(on_ray[2]),
        "same_records_on_all_paths": not differ, "differing_seeds": differ,
        "code_unchanged_during_run": _code_digest() == code_before,
        "episode_kind": "full episodes (robot.yaml's task, recording off)",
        "load_average_1min": round(os.getloadavg()[0], 2),
        "machine": platform.processor() or platform.machine(), "cores": os.cpu_count()}))


if __name__ == "__main__":
    main()
