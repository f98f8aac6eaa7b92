"""Episode records -> BiAffordance training batches: both observed clouds resampled to a fixed size
(each contact point kept as a cloud point, so its index is exact up to the nearest observed point),
the target S' = M S, the flags and the labels."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from models.data.episodes import EpisodeRecord
from models.predictors.affordance import AffordanceBatch


@dataclass(frozen=True)
class AffordanceDataSettings:
    scene_points: int = 2048  # both parts together
    target_points: int = 2048


def resample(points: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    return points[rng.choice(len(points), n, replace=len(points) < n)]


def record_arrays(rec: EpisodeRecord, settings: AffordanceDataSettings, rng: np.random.Generator) -> dict:
    half = settings.scene_points // 2
    clouds, contact_idx = [], []
    for j in (0, 1):
        pts = rec.observed_points[j]
        sub = resample(pts, half, rng)
        nearest = int(np.argmin(np.linalg.norm(pts - rec.contact_points[j], axis=1)))
        slot = int(rng.integers(half))
        sub[slot] = pts[nearest]
        clouds.append(sub)
        contact_idx.append(slot + j * half)
    M = rec.alignment.astype(np.float64)
    th = settings.target_points // 2
    target = [(resample(rec.imaginary[j], th, rng) @ M[:3, :3].T + M[:3, 3]) for j in (0, 1)]
    flags = np.zeros((2 * half, 2), np.float32)
    flags[:half, 0] = 1.0
    flags[half:, 1] = 1.0
    tflags = np.zeros((2 * th, 2), np.float32)
    tflags[:th, 0] = 1.0
    tflags[th:, 1] = 1.0
    return {"scene": np.concatenate(clouds), "scene_flags": flags, "target": np.concatenate(target),
            "target_flags": tflags, "direction": rec.disassembly_dir, "p1": contact_idx[0], "p2": contact_idx[1],
            "r1": rec.orientations[0], "r2": rec.orientations[1], "success": float(rec.success),
            "first_grasp_failed": rec.failure_phase == "first_grasp"}


def make_affordance_batch(records: list[EpisodeRecord], settings: AffordanceDataSettings,
                          rng: np.random.Generator) -> AffordanceBatch:
    rows = [record_arrays(r, settings, rng) for r in records]

    def stack(key: str, dtype=torch.float32) -> torch.Tensor:
        return torch.as_tensor(np.stack([np.asarray(r[key]) for r in rows]), dtype=dtype)

    return AffordanceBatch(stack("scene"), stack("scene_flags"), stack("target"), stack("target_flags"),
                           stack("direction"), stack("p1", torch.long), stack("p2", torch.long), stack("r1"),
                           stack("r2"), stack("success"), stack("first_grasp_failed", torch.bool))
