"""The two training jobs: the shape model (disassembly + transformation) on a PairSet, the
BiAffordance predictor on an episode directory, each with its validation metrics."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from models.data.affordance_data import AffordanceDataSettings, make_affordance_batch
from models.data.episodes import EpisodeRecord, EpisodeStore
from models.data.pairs import PairSet, SceneSettings, direction_feasible, make_shape_batch
from models.geometry import geodesic_angle
from models.predictors.affordance import AffordanceConfig, BiAffordance
from models.predictors.shape_model import ShapeModel, ShapeModelConfig
from models.train import TrainConfig, Trainer, to_device


def split_pairs(pairs: PairSet, val_fraction: float, seed: int) -> tuple[PairSet, PairSet]:
    order = np.random.default_rng(seed).permutation(len(pairs))
    n_val = max(1, int(round(val_fraction * len(pairs)))) if len(pairs) > 1 else 0
    return pairs.subset(np.sort(order[n_val:])), pairs.subset(np.sort(order[:n_val]) if n_val else order)


@torch.no_grad()
def evaluate_shape_model(model: ShapeModel, pairs: PairSet, settings: SceneSettings, seed: int = 12345,
                         rotations: int = 2) -> dict[str, float]:
    """On each pair under `rotations` random poses: the fraction of predicted disassembly directions
    that are feasible; the angle (deg) between the predicted direction carried by the predicted M and
    the target's robot-to-robot axis (what alignment needs); the rotation error (deg, against the
    target built from the drawn label direction, so it includes the spread of the feasible set) and
    the translation error (m) of M."""
    model.eval()
    g = torch.Generator().manual_seed(seed)
    feasible, axis, rot, trans = [], [], [], []
    for _ in range(rotations):
        index = np.arange(len(pairs))
        batch = to_device(make_shape_batch(pairs, index, settings, g), next(model.parameters()).device)
        pred = model.predict(batch.part1, batch.part2, batch.scene, batch.scene_flags)
        for b, i in enumerate(index):  # back to the object frame: S = Q x
            d_obj = batch.Q[b].double().cpu().numpy().T @ pred.direction[b].double().cpu().numpy()
            feasible.append(direction_feasible(pairs, int(i), d_obj))
        v_pred = (pred.transformation.R @ pred.direction.unsqueeze(-1)).squeeze(-1)
        v_goal = (batch.R_gt @ batch.direction.unsqueeze(-1)).squeeze(-1)
        axis.append(torch.rad2deg(torch.acos((v_pred * v_goal).sum(-1).clamp(-1.0, 1.0))))
        rot.append(torch.rad2deg(geodesic_angle(pred.transformation.R, batch.R_gt)))
        trans.append((pred.transformation.t - batch.t_gt).norm(dim=-1))
    return {"feasible_fraction": float(np.mean(feasible)), "axis_err_deg": float(torch.cat(axis).mean()),
            "axis_err_deg_median": float(torch.cat(axis).median()),
            "rot_err_deg": float(torch.cat(rot).mean()),
            "trans_err_m": float(torch.cat(trans).mean())}


def shape_trainer(pairs: PairSet, out_dir: Path, config: TrainConfig, model_config: ShapeModelConfig = ShapeModelConfig(),
                  scene: SceneSettings = SceneSettings(), val_fraction: float = 0.2) -> Trainer:
    train, val = split_pairs(pairs, val_fraction, config.seed)
    torch.manual_seed(config.seed)
    model = ShapeModel(model_config)
    scene = SceneSettings(**{**scene.as_dict(), "points_per_part": model_config.disassembly.points_per_part,
                             "scene_points": model_config.scene_points})

    def make_batch(step: int, g: torch.Generator, rng: np.random.Generator):
        return make_shape_batch(train, rng.integers(len(train), size=config.batch_size), scene, g)

    return Trainer("shape_model", model, model_config, make_batch, lambda m: evaluate_shape_model(m, val, scene),
                   {"hash": pairs.digest(), "pairs": len(pairs), "train": list(train.names), "val": list(val.names),
                    "scene": scene.as_dict()}, config, Path(out_dir))


def auc(scores: np.ndarray, labels: np.ndarray) -> float | None:
    """Area under the ROC curve (the chance a positive outranks a negative, ties half); None with one class."""
    pos, neg = scores[labels > 0.5], scores[labels <= 0.5]
    if len(pos) == 0 or len(neg) == 0:
        return None
    wins = (pos[:, None] > neg[None, :]).sum() + 0.5 * (pos[:, None] == neg[None, :]).sum()
    return float(wins / (len(pos) * len(neg)))


@torch.no_grad()
def evaluate_affordance(model: BiAffordance, records: list[EpisodeRecord], settings: AffordanceDataSettings,
                        seed: int = 12345) -> dict[str, float]:
    """On held-out episodes: critic 2's binary cross-entropy on the outcome (the validation loss: the
    other heads' targets come from the model itself), its accuracy and AUC, and critic 1's AUC on the
    outcome (each AUC only when both outcomes occur); how far the affordance maps and critic 1 are from
    the targets the critics give them (`loss_affordance1/2`, `loss_critic1`: mean absolute errors) and
    the actors' loss on the successful episodes (`loss_actor1/2`)."""
    model.eval()
    if not records:
        return {}
    batch = to_device(make_affordance_batch(records, settings, np.random.default_rng(seed)),
                      next(model.parameters()).device)
    torch.manual_seed(seed)  # the targets sample the actors
    losses = {f"loss_{k}": float(v) for k, v in model.loss(batch).items() if k not in ("critic2", "total")}
    ctx = model.encode(batch.scene, batch.scene_flags, batch.target, batch.target_flags, batch.direction)
    g1 = model.g1_feature(ctx, batch.p1, batch.r1)
    c2 = model.cond2(ctx, batch.p2, g1)
    critic2 = model.critic(2, c2, batch.r2)
    critic1 = model.critic(1, model.cond1(ctx, batch.p1), batch.r1)
    labels = batch.success.cpu().numpy()
    out = {"critic2_bce": float(torch.nn.functional.binary_cross_entropy(critic2, batch.success)),
           "critic2_accuracy": float(((critic2 > 0.5).float() == batch.success).float().mean()),
           **losses}
    for name, scores in (("critic2_auc", critic2), ("critic1_auc", critic1)):
        if (value := auc(scores.cpu().numpy(), labels)) is not None:
            out[name] = value
    return out


def held_out_count(episodes: int, val_fraction: float) -> int:
    """How many of `episodes` `affordance_trainer` holds out: the fraction, at least one, never all."""
    return min(max(1, int(round(val_fraction * episodes))), episodes - 1) if episodes > 1 else 0


def affordance_trainer(store: EpisodeStore, out_dir: Path, config: TrainConfig,
                       model_config: AffordanceConfig = AffordanceConfig(),
                       data: AffordanceDataSettings = AffordanceDataSettings(), val_fraction: float = 0.2,
                       train_limit: int | None = None) -> Trainer:
    """`train_limit`: train on only the first that many of the training episodes, validate on the same
    held-out ones (a learning curve, benchmarks/affordance_curve.py)."""
    records = list(store.records())
    if not records:
        raise ValueError(f"{store.root}: no episodes to train on")
    order = np.random.default_rng(config.seed).permutation(len(records))
    n_val = held_out_count(len(records), val_fraction)
    val = [records[i] for i in order[:n_val]]
    train = [records[i] for i in order[n_val:]][:train_limit]
    torch.manual_seed(config.seed)
    model = BiAffordance(model_config)

    def make_batch(step: int, g: torch.Generator, rng: np.random.Generator):
        return make_affordance_batch([train[i] for i in rng.integers(len(train), size=config.batch_size)], data, rng)

    return Trainer("affordance", model, model_config, make_batch, lambda m: evaluate_affordance(m, val, data),
                   {"hash": store.digest(), "episodes": len(records), "train": len(train), "val": len(val),
                    "val_seeds": sorted(r.meta["seed"] for r in val if "seed" in r.meta),
                    "positives": sum(bool(r.success) for r in records), "source": str(store.root),
                    "collections": sorted({str(r.meta["collection"]) for r in records if "collection" in r.meta}),
                    "settings": {"scene_points": data.scene_points, "target_points": data.target_points}},
                   config, Path(out_dir))
