"""Benchmark the fractured-object build: per instance shape + fracture + convex decomposition on one
core (fresh cache), then cache hits. Prints ONE JSON object.

    python benchmarks/objects_build.py [--instances-per-category 1] [--pieces 2] [--hits 20]

Targets (issue 3): build <= 10 s per instance, cache hit <= 50 ms.
"""
from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")  # one core, as the target is stated

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from objects import CATEGORIES, ObjectSpec, load_asset  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--instances-per-category", type=int, default=1)
    parser.add_argument("--pieces", type=int, default=2)
    parser.add_argument("--hits", type=int, default=20, help="cache-hit loads per asset")
    args = parser.parse_args()
    load_at_start = round(os.getloadavg()[0], 2)
    builds, cpu, hits, per_category, faces, hulls = [], [], [], {}, [], []
    with tempfile.TemporaryDirectory() as cache:
        for category in CATEGORIES:
            for instance in range(args.instances_per_category):
                spec = ObjectSpec(category=category, instance=instance, pieces=args.pieces)
                start, cpu_start = time.perf_counter(), time.process_time()
                asset = load_asset(spec, Path(cache))
                builds.append(time.perf_counter() - start)
                cpu.append(time.process_time() - cpu_start)
                per_category.setdefault(category, []).append(round(builds[-1], 2))
                faces += [len(p.seam_face_mask) for p in asset.pieces]
                hulls += [len(p.collision_objs) for p in asset.pieces]
                for _ in range(args.hits):
                    start = time.perf_counter()
                    load_asset(spec, Path(cache))
                    hits.append((time.perf_counter() - start) * 1000)
    print(json.dumps({
        "build_s_median": round(statistics.median(builds), 3),
        "build_s_max": round(max(builds), 3),
        "build_cpu_s_median": round(statistics.median(cpu), 3),  # one thread: unaffected by other load
        "build_cpu_s_max": round(max(cpu), 3),
        "cache_hit_ms_median": round(statistics.median(hits), 3),
        "cache_hit_ms_max": round(max(hits), 3),
        "instances": len(builds),
        "categories": len(CATEGORIES),
        "pieces": args.pieces,
        "build_s_by_category": per_category,
        "faces_per_piece_median": statistics.median(faces),
        "convex_parts_per_piece_median": statistics.median(hulls),
        "targets": {"build_s": 10.0, "cache_hit_ms": 50.0},
        "conditions": {
            "machine": platform.machine(), "cpus": os.cpu_count(), "python": platform.python_version(),
            "omp_num_threads": os.environ["OMP_NUM_THREADS"], "load_average_1min_at_start": load_at_start,
            "load_average_1min_at_end": round(os.getloadavg()[0], 2),
            "builds": "sequential, fresh temporary cache",
        },
    }))


if __name__ == "__main__":
    main()
