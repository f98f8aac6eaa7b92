"""The shape model (disassembly direction + alignment transformation) on instances it was not trained
on: the fraction of predicted disassembly directions that are feasible (part 2 slides free of part 1
along it) and the angle between the predicted direction carried by the predicted M and the robot line
(median and mean), each pair under several random poses. Prints one JSON object.

    python benchmarks/shape_model.py [--checkpoints models/weights] [--split novel_instances] [--instances 4]

The pairs are built from the objects package (cached by content hash, like the training pairs)."""
from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import torch  # noqa: E402

from models.data.pairs import SceneSettings, build_pairs_from_objects  # noqa: E402
from models.policy import load_shape_model  # noqa: E402
from models.ship import SHIPPED  # noqa: E402
from models.training_jobs import evaluate_shape_model  # noqa: E402


def main() -> None:
    from objects import NOVEL_CATEGORIES, TRAIN_CATEGORIES, ObjectSpec
    from objects.split import instances_in_split

    ap = argparse.ArgumentParser()
    ap.add_argument("--checkpoints", type=Path, default=SHIPPED)
    ap.add_argument("--split", default="novel_instances", choices=["train", "novel_instances", "novel_categories"])
    ap.add_argument("--instances", type=int, default=4, help="per category, the split's first N")
    ap.add_argument("--rotations", type=int, default=4, help="random poses per pair")
    args = ap.parse_args()
    torch.set_num_threads(2)
    cats = NOVEL_CATEGORIES if args.split == "novel_categories" else TRAIN_CATEGORIES
    specs = [ObjectSpec(category=c, instance=i, seed=0) for c in cats
             for i in instances_in_split(c, args.split, args.instances)]
    t = time.perf_counter()
    pairs = build_pairs_from_objects(specs)
    built_s = time.perf_counter() - t
    model = load_shape_model(args.checkpoints)
    scene = SceneSettings(points_per_part=model.config.disassembly.points_per_part,
                          scene_points=model.config.scene_points)
    t = time.perf_counter()
    metrics = evaluate_shape_model(model, pairs, scene, rotations=args.rotations)
    manifest = json.loads((args.checkpoints / "shape_model.json").read_text())
    print(json.dumps({
        "split": args.split, "pairs": len(pairs), "rotations": args.rotations,
        "feasible_fraction": round(metrics["feasible_fraction"], 3),
        "axis_err_deg_median": round(metrics["axis_err_deg_median"], 2),
        "axis_err_deg_mean": round(metrics["axis_err_deg"], 2),
        "rot_err_deg_mean": round(metrics["rot_err_deg"], 2), "trans_err_m_mean": round(metrics["trans_err_m"], 4),
        "label_feasible_fraction": round(float(pairs.feasible.mean()), 3),
        "targets": {"feasible_fraction": ">= 0.9", "axis_err_deg_median": "<= 10"},
        "conditions": {"checkpoints": str(args.checkpoints), "trained_step": manifest.get("step"),
                       "trained_on": manifest.get("data", {}).get("pairs"), "pairs_built_s": round(built_s, 1),
                       "eval_s": round(time.perf_counter() - t, 1), "machine": platform.machine()},
    }))


if __name__ == "__main__":
    main()
