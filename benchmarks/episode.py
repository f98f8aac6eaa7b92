"""Wall and sim time of full episodes (robot.yaml's task, recording on) on this machine. Prints one JSON
object: {"episode_wall_s_median", "sim_s_median", ...conditions}. Usage:
  python benchmarks/episode.py [--episodes 3] [--impl heuristic|oracle] [--set PATH=VALUE ...]"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import tempfile
from pathlib import Path

from runtime.config import load_config
from runtime.episode import run_episode

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--episodes", type=int, default=3)
    ap.add_argument("--impl", default="heuristic")
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    args = ap.parse_args()
    overrides = [f"task.states.{s}.impl={args.impl}" for s in ("pick", "align", "assemble")] + args.overrides
    walls, sims, statuses = [], [], []
    with tempfile.TemporaryDirectory() as out:
        for seed in range(args.episodes):
            cfg = load_config(ROOT / "robot.yaml", [*overrides, f"seed={seed}"])
            v = run_episode(cfg, Path(out)).verdict
            walls.append(v.wall_time)
            sims.append(v.sim_time)
            statuses.append(v.status)
    print(json.dumps({"episode_wall_s_median": statistics.median(walls), "sim_s_median": statistics.median(sims),
                      "episodes": args.episodes, "impl": args.impl, "statuses": statuses,
                      "object": cfg.scene.object.model_dump(mode="json") if cfg.scene.object else None,
                      "machine": platform.processor() or platform.machine(), "cores": os.cpu_count()}))


if __name__ == "__main__":
    main()
