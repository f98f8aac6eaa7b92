"""How well the camera-based skills know where the pieces lie before they plan: each piece of N seeded
novel-instance scenes registered on the table from the first settled camera view (skills/piece_poses.py,
perception/registration.py) and compared with the simulator's ground truth. Prints one JSON object:
{"within_15deg", "median_dp_mm", "median_dq_deg", "wall_s_per_piece_median", "cpu_s_per_piece_median",
...conditions: pieces, scenes, split, cores, the 1-minute load average before and after}. The CPU time is
this process's own: on a shared machine it moves less with the load than the wall time. Usage:
  python benchmarks/registration.py [--scenes 20] [--split novel_instances]"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from runtime.config import load_config  # noqa: E402
from skills.base import Result  # noqa: E402
from skills.geometry import pose_error  # noqa: E402
from skills.pick import PickSkill  # noqa: E402
from skills.piece_poses import register_on_table  # noqa: E402

RESULTS: list[dict] = []  # filled by the skill below (one process, sequential episodes)


class RegisterOnTable(PickSkill):
    """A `pick` that only looks: registers both pieces on the settled table and scores them (against the
    simulator's truth, which it declares it reads)."""

    uses_truth = True

    def run(self):
        ctx = self.ctx
        obs = yield from self._settled_observation()
        t0, cpu0 = time.perf_counter(), time.process_time()
        poses = register_on_table(ctx, obs)
        wall = (time.perf_counter() - t0) / max(1, len(poses))
        cpu = (time.process_time() - cpu0) / max(1, len(poses))
        truth = ctx.truth.object_poses()
        for part, X in poses.items():
            dp, dq = pose_error(X, truth[part])
            RESULTS.append({"category": ctx.cfg.scene.object.category, "instance": ctx.cfg.scene.object.instance,
                            "seed": ctx.cfg.seed, "part": part, "dp_mm": dp * 1000, "dq_deg": dq,
                            "wall_s": wall, "cpu_s": cpu})
        return Result.ok("registered")


def main() -> None:
    from runtime.episode import run_episode
    from runtime.evaluate import episode_specs

    ap = argparse.ArgumentParser()
    ap.add_argument("--scenes", type=int, default=20)
    ap.add_argument("--split", default="novel_instances")
    args = ap.parse_args()
    import registration  # this file as a module: the copy the task's dotted path imports
    load_before = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as out:
        for spec in episode_specs(args.split, args.scenes):
            cfg = load_config(ROOT / "robot.yaml", [
                f"seed={spec.seed}", f"scene.placement_seed={spec.seed}", f"scene.object.category={spec.category}",
                f"scene.object.instance={spec.instance}", "recording.enabled=false",
                "task.states.pick.impl=registration:RegisterOnTable", "task.states.pick.transitions.succeeded=done"])
            run_episode(cfg, Path(out))
    rows = registration.RESULTS
    dq = [r["dq_deg"] for r in rows]
    print(json.dumps({
        "within_15deg": sum(d <= 15.0 for d in dq) / max(1, len(dq)),
        "median_dp_mm": statistics.median(r["dp_mm"] for r in rows),
        "median_dq_deg": statistics.median(dq),
        "wall_s_per_piece_median": statistics.median(r["wall_s"] for r in rows),
        "cpu_s_per_piece_median": statistics.median(r["cpu_s"] for r in rows),
        "pieces": len(rows), "scenes": args.scenes, "split": args.split,
        "off_by_more_than_15deg": [f"{r['category']} {r['instance']} seed {r['seed']} {r['part']}: {r['dq_deg']:.0f} deg"
                                   for r in rows if r["dq_deg"] > 15.0],
        "machine": platform.processor() or platform.machine(), "cores": os.cpu_count(),
        "load_1min_before": load_before, "load_1min_after": os.getloadavg()[0], "niceness": os.nice(0)}))


if __name__ == "__main__":
    main()
