"""Full learned inference (disassembly + transformation + M1/M2 sampling with the reference's counts:
10 points x 10 actor samples per gripper) on 2048-point clouds, at 1 and 2 threads; peak memory;
training throughput of each predictor. Prints one JSON object.

    python benchmarks/inference.py [--checkpoints DIR] [--runs 30]

Without --checkpoints it times freshly initialised networks of the default sizes (timing does not
depend on the weights)."""
from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402
import torch  # noqa: E402

from models.data.affordance_data import AffordanceDataSettings, make_affordance_batch  # noqa: E402
from models.data.pairs import SceneSettings, make_shape_batch  # noqa: E402
from models.data.synthetic import synthetic_cut_box_pairs, synthetic_episode  # noqa: E402
from models.policy import LearnedPolicy  # noqa: E402
from models.predictors.affordance import BiAffordance  # noqa: E402
from models.predictors.shape_model import ShapeModel  # noqa: E402
from perception.observation import Observation, PartCloud  # noqa: E402


def observation(points: int = 2048) -> Observation:
    pairs = synthetic_cut_box_pairs(1, seed=0, points_per_piece=points)
    p, n = pairs.points[0].astype(np.float64), pairs.normals[0].astype(np.float64)
    half = points // 2
    parts = {"a": PartCloud(p[0][:half] + [0.5, -0.2, 0.05], n[0][:half]),
             "b": PartCloud(p[1][:half] + [0.5, 0.2, 0.05], n[1][:half])}
    return Observation(parts=parts, scene=np.concatenate([c.points for c in parts.values()]), time=0.0,
                       imaginary={"a": p[0], "b": p[1]})


def time_inference(policy: LearnedPolicy, obs: Observation, threads: int, runs: int) -> dict:
    policy.threads = threads
    rng = np.random.default_rng(0)
    for _ in range(3):
        policy.plan(obs, ("left", "right"), rng)
    ms = []
    for _ in range(runs):
        t = time.perf_counter()
        policy.plan(obs, ("left", "right"), rng)
        ms.append((time.perf_counter() - t) * 1e3)
    return {"median": float(np.median(ms)), "p99": float(np.percentile(ms, 99)), "min": float(np.min(ms))}


def train_throughput(model: torch.nn.Module, make_batch, batch_size: int, steps: int = 5) -> float:
    model.train()
    opt = torch.optim.Adam(model.parameters(), 1e-3)
    batches = [make_batch(i) for i in range(steps + 1)]
    for i, b in enumerate(batches):
        if i == 1:
            t = time.perf_counter()
        loss = model.loss(b)["total"]
        opt.zero_grad()
        loss.backward()
        opt.step()
    return batch_size * steps / (time.perf_counter() - t)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--checkpoints", type=Path)
    ap.add_argument("--runs", type=int, default=30)
    ap.add_argument("--train-batch", type=int, default=8)
    args = ap.parse_args()
    torch.manual_seed(0)
    if args.checkpoints:
        policy = LearnedPolicy.from_checkpoints(args.checkpoints)
    else:
        policy = LearnedPolicy(ShapeModel(), BiAffordance())
    obs = observation()
    timings = {t: time_inference(policy, obs, t, args.runs) for t in (1, 2)}
    rss_inference = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    torch.set_num_threads(2)
    sm, af = policy.shape_model, policy.affordance
    pairs = synthetic_cut_box_pairs(8, points_per_piece=2048)
    scene = SceneSettings(points_per_part=sm.config.disassembly.points_per_part, scene_points=sm.config.scene_points)
    shape_rate = train_throughput(sm, lambda i: make_shape_batch(
        pairs, np.arange(args.train_batch) % len(pairs), scene, torch.Generator().manual_seed(i)), args.train_batch)
    rng = np.random.default_rng(0)
    records = [synthetic_episode(rng, pairs, i % len(pairs)) for i in range(32)]
    data = AffordanceDataSettings()
    aff_rate = train_throughput(af, lambda i: make_affordance_batch(
        [records[(i * args.train_batch + j) % 32] for j in range(args.train_batch)], data, rng), args.train_batch)
    print(json.dumps({
        "full_inference_ms_median": {"threads_1": round(timings[1]["median"], 1), "threads_2": round(timings[2]["median"], 1)},
        "full_inference_ms_p99": {"threads_1": round(timings[1]["p99"], 1), "threads_2": round(timings[2]["p99"], 1)},
        "full_inference_ms_min": {"threads_1": round(timings[1]["min"], 1), "threads_2": round(timings[2]["min"], 1)},
        "peak_rss_mb": round(rss_inference, 1),
        "peak_rss_mb_incl_training": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
        "train_samples_per_s": {"shape_model (disassembly+transformation)": round(shape_rate, 2),
                                "biaffordance": round(aff_rate, 2), "batch": args.train_batch, "threads": 2},
        "conditions": {
            "machine": platform.processor() or platform.machine(), "cpus": os.cpu_count(),
            "load_avg_1min": round(os.getloadavg()[0], 2), "torch": torch.__version__,
            "observed_points": sum(len(p.points) for p in obs.parts.values()),
            "imaginary_points_per_part": len(obs.imaginary["a"]),
            "network_points": {"vn_dgcnn_per_part": sm.config.disassembly.points_per_part,
                               "scene": sm.config.scene_points,
                               "pointnet2_npoints": list(af.config.scene.sampling.npoints)},
            "sampling": {"points": af.config.infer_points, "actor_samples_per_point": af.config.infer_samples,
                         "top_fraction": af.config.top_fraction},
            "runs": args.runs, "checkpoints": str(args.checkpoints) if args.checkpoints else "untrained defaults"},
    }))


if __name__ == "__main__":
    main()
