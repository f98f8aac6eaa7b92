"""`runtime collect robot.yaml --episodes N --out DIR [--workers W] [--ray ADDRESS] [--seed-start S]
[--instances K] [--set ...]` and `runtime collect-merge DEST SRC...`."""
from __future__ import annotations

import json
from pathlib import Path

from runtime.evaluate import add_ray_argument


def cmd_collect(args) -> int:
    from runtime.collect.collector import collect
    from runtime.collect.folder import CollectionMismatch
    from runtime.config import ConfigError

    if args.episodes < 1 or args.instances < 1:
        print("error: --episodes and --instances must be at least 1")
        return 2
    try:
        stats = collect(args.config, args.overrides, args.episodes, args.out, args.workers, args.ray,
                        args.seed_start, args.instances)
    except (ConfigError, CollectionMismatch) as exc:
        print(f"error: {exc}")
        return 2
    print(f"collected {stats.episodes} episodes in {stats.wall_s:.0f} s ({stats.episodes_per_hour:.0f} episodes/h): "
          f"{stats.recorded} recorded, {stats.positives} positive, {stats.skipped} without a record")
    print(f"{args.out}: {stats.total_records} records, {stats.total_positives} positive")
    return 0


def cmd_merge(args) -> int:
    from runtime.collect.folder import CollectionMismatch, merge

    try:
        print(json.dumps(merge(args.dest, args.sources)))
    except CollectionMismatch as exc:
        print(f"error: {exc}")
        return 2
    return 0


def add_subcommands(sub) -> None:
    p = sub.add_parser("collect", help="seeded heuristic episodes over the training split -> training records")
    p.add_argument("config", type=Path)
    p.add_argument("--episodes", type=int, required=True, help="seeds seed-start .. seed-start + N - 1")
    p.add_argument("--out", type=Path, required=True, help="collection folder (rerun to continue it)")
    p.add_argument("--workers", type=int, default=None,
                   help="episodes at a time (default: the core count; on Ray the cluster's CPUs)")
    add_ray_argument(p)
    p.add_argument("--seed-start", type=int, default=0, help="first seed (disjoint ranges for parallel collectors)")
    p.add_argument("--instances", type=int, default=10, help="train-split instances per category in the pool")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="PATH=VALUE")
    p.set_defaults(func=cmd_collect)
    p = sub.add_parser("collect-merge", help="merge collection folders of one collection (seeds kept once)")
    p.add_argument("dest", type=Path)
    p.add_argument("sources", type=Path, nargs="+")
    p.set_defaults(func=cmd_merge)
