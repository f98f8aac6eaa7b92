"""The colours the services' recordings draw with: one per part, and a scale for per-point scores."""
from __future__ import annotations

import numpy as np


def part_colour(index: int) -> tuple[int, int, int]:
    """A fixed, distinct colour per part index."""
    palette = [(230, 97, 1), (94, 60, 153), (27, 158, 119), (231, 41, 138), (102, 166, 30), (230, 171, 2)]
    return palette[index % len(palette)]


def score_colours(scores: np.ndarray) -> np.ndarray:
    """Scores in [0, 1] (affordance) -> RGB uint8, blue (0) through red (1)."""
    s = np.clip(np.asarray(scores, dtype=np.float64), 0.0, 1.0)[:, None]
    low, high = np.array([49, 54, 149]), np.array([215, 48, 39])
    return (low + (high - low) * s).astype(np.uint8)
