"""`runtime train disassembly|affordance` and `runtime build-pairs`: `add_subcommands(subparsers)`
registers them; `python -m models.cli ...` runs them standalone.

  build-pairs --out FILE [--split train|novel_instances|novel_categories] [--categories Mug,Bowl]
              [--instances N] [--points P] [--dirs K]
  train disassembly --data DIR|FILE [--out DIR] [--steps N] [--seed S] [--resume]
  train affordance --data EPISODE_DIR [--out DIR] [--steps N] [--seed S] [--resume]
  make-synthetic-episodes --out DIR [--n N]    (SYNTHETIC records, for smoke runs)
  ship-checkpoint --from DIR [--to models/weights]   (the weights `policy: learned` loads by default)

`train disassembly` trains the shape model (disassembly + transformation predictors, trained
together as in the paper) on a pair set: a .npz written by build-pairs, or a directory holding
exactly one."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np


def _pairs_path(data: Path) -> Path:
    if data.is_file():
        return data
    found = sorted(data.glob("*.npz")) if data.is_dir() else []
    if len(found) != 1:
        raise SystemExit(f"--data {data}: expected a pair-set .npz or a directory with exactly one, found {len(found)}")
    return found[0]


def _train(args: argparse.Namespace) -> int:
    from models.data.episodes import EpisodeStore
    from models.data.pairs import PairSet
    from models.train import TrainConfig
    from models.training_jobs import affordance_trainer, shape_trainer

    config = TrainConfig(steps=args.steps, seed=args.seed, batch_size=args.batch_size, val_every=args.val_every,
                         checkpoint_every=args.checkpoint_every, threads=args.threads, device=args.device)
    out = Path(args.out)
    if args.what == "disassembly":
        trainer = shape_trainer(PairSet.load(_pairs_path(Path(args.data))), out, config)
    else:
        trainer = affordance_trainer(EpisodeStore(Path(args.data)), out, config)
    result = trainer.run(resume=args.resume)
    print(json.dumps({"checkpoint": str(out), "step": result["step"], "metrics": result["metrics"]}))
    return 0


def _build_pairs(args: argparse.Namespace) -> int:
    from objects import NOVEL_CATEGORIES, TRAIN_CATEGORIES, ObjectSpec
    from objects.split import instances_in_split

    from models.data.pairs import build_pairs_from_objects

    default = NOVEL_CATEGORIES if args.split == "novel_categories" else TRAIN_CATEGORIES
    cats = args.categories.split(",") if args.categories else list(default)
    specs = [ObjectSpec(category=c, instance=i, seed=0)
             for c in cats for i in instances_in_split(c, args.split, args.instances)]
    if not specs:
        raise SystemExit(f"build-pairs: no instance of {', '.join(cats)} is in split {args.split!r}")
    pairs = build_pairs_from_objects(specs, points_per_piece=args.points, n_dirs=args.dirs)
    pairs.save(Path(args.out))
    print(json.dumps({"pairs": len(pairs), "split": args.split, "out": args.out,
                      "feasible_fraction": float(pairs.feasible.mean())}))
    return 0


def _synthetic_episodes(args: argparse.Namespace) -> int:
    from models.data.episodes import EpisodeStore
    from models.data.synthetic import synthetic_cut_box_pairs, synthetic_episode

    rng = np.random.default_rng(args.seed)
    pairs = synthetic_cut_box_pairs(max(1, args.n // 4), seed=args.seed)
    store = EpisodeStore(Path(args.out))
    for i in range(args.n):
        store.append(synthetic_episode(rng, pairs, i % len(pairs)))
    print(json.dumps({"episodes": len(store), "out": args.out}))
    return 0


def _ship(args: argparse.Namespace) -> int:
    from models.ship import ship_checkpoints

    manifests = ship_checkpoints(Path(args.src), Path(args.to))
    print(json.dumps({"to": args.to, **{kind: {"step": m.get("step"), "metrics": m.get("metrics"),
                                               "weights_sha256": m["weights_sha256"]}
                                        for kind, m in manifests.items()}}))
    return 0


def add_subcommands(subparsers: argparse._SubParsersAction) -> None:
    train = subparsers.add_parser("train", help="train a BiAssemble predictor")
    train.add_argument("what", choices=["disassembly", "affordance"])
    train.add_argument("--data", required=True, help="pair set (.npz or its folder) or episode directory")
    train.add_argument("--out", default="runs/checkpoints")
    train.add_argument("--steps", type=int, default=2000)
    train.add_argument("--seed", type=int, default=0)
    train.add_argument("--batch-size", type=int, default=8)
    train.add_argument("--val-every", type=int, default=100)
    train.add_argument("--checkpoint-every", type=int, default=100)
    train.add_argument("--threads", type=int, default=2)
    train.add_argument("--device", default="cpu", help="torch device to train on (cpu, cuda, ...)")
    train.add_argument("--resume", action="store_true")
    train.set_defaults(func=_train)
    build = subparsers.add_parser("build-pairs", help="disassembly training pairs from the objects package")
    build.add_argument("--out", required=True)
    build.add_argument("--split", default="train", choices=["train", "novel_instances", "novel_categories"],
                       help="which side of the object split the instances come from (train for training)")
    build.add_argument("--categories", default="")
    build.add_argument("--instances", type=int, default=4, help="instances per category, the split's first N")
    build.add_argument("--points", type=int, default=2048)
    build.add_argument("--dirs", type=int, default=500)
    build.set_defaults(func=_build_pairs)
    syn = subparsers.add_parser("make-synthetic-episodes", help="SYNTHETIC episode records for smoke runs")
    syn.add_argument("--out", required=True)
    syn.add_argument("--n", type=int, default=64)
    syn.add_argument("--seed", type=int, default=0)
    syn.set_defaults(func=_synthetic_episodes)
    from models.ship import SHIPPED

    ship = subparsers.add_parser("ship-checkpoint", help="a training folder's weights into the shipped checkpoint")
    ship.add_argument("--from", dest="src", required=True, help="the folder `train disassembly|affordance` wrote")
    ship.add_argument("--to", default=str(SHIPPED), help="default: models/weights, what `policy: learned` loads")
    ship.set_defaults(func=_ship)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m models.cli")
    add_subcommands(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
