"""BiAffordance's learning curve on collected episodes: the same held-out episodes, training sets of
growing size (the first N of the same shuffled training episodes), each trained for the same steps;
critic 2's AUC, accuracy and cross-entropy on the outcome and critic 1's AUC. Prints one JSON object.

    python benchmarks/affordance_curve.py --data runs/checkpoint/data/episodes [--steps 600] [--sizes 25,50,100]

Read off the gain from more data: where the AUC still rises at the largest size, collecting more
(`runtime collect`, on a cluster with `--ray`) is what the model needs."""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from models.data.episodes import EpisodeStore  # noqa: E402
from models.train import TrainConfig  # noqa: E402
from models.training_jobs import affordance_trainer, held_out_count  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", type=Path, required=True)
    ap.add_argument("--steps", type=int, default=600)
    ap.add_argument("--sizes", default="", help="training-set sizes (default: a quarter, a half, all)")
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    store = EpisodeStore(args.data)
    records = list(store.records())
    n = len(records)
    n_train = n - held_out_count(n, 0.2)
    sizes = [int(s) for s in args.sizes.split(",")] if args.sizes else sorted({max(4, n_train // 4),
                                                                                 max(4, n_train // 2), n_train})
    config = TrainConfig(steps=args.steps, val_every=args.steps, checkpoint_every=args.steps, threads=args.threads)
    rows = []
    for size in sizes:
        t = time.perf_counter()
        with tempfile.TemporaryDirectory() as out:
            trainer = affordance_trainer(store, Path(out), config, train_limit=size)
            metrics = trainer.run(progress=False)["metrics"]
        rows.append({"train_episodes": size, **{k: round(metrics[k], 3) for k in
                                                 ("critic2_auc", "critic2_accuracy", "critic2_bce", "critic1_auc")
                                                 if k in metrics}, "train_s": round(time.perf_counter() - t, 1)})
    positives = sum(bool(r.success) for r in records)
    print(json.dumps({"curve": rows, "conditions": {"episodes": n, "positives": positives, "held_out": n - n_train,
                                                    "steps": args.steps, "data": str(args.data)}}))


if __name__ == "__main__":
    main()
