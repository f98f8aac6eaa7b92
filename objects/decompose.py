"""Convex decomposition of a fragment for collision (coacd), with settings fast enough for 2 cores.

coacd's defaults take ~100 s for a 1k-face fragment here; with preprocessing off, a concavity
threshold of 0.1, 20 MCTS iterations of 15 nodes and 1000 samples, a 1-5k-face fragment takes
0.3-3 s of one core and keeps the seam's relief in 5-20 convex parts (a single convex hull would
erase it, which is what Drake does to a `Mesh` collision shape). Fewer samples/iterations than
coacd's fast presets cut the CPU time by a third at the same part count and hull volume.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import coacd
import numpy as np
import trimesh

from objects.errors import ObjectError

DECOMPOSE_VERSION = 1


@dataclass(frozen=True)
class DecompositionSettings:
    threshold: float = 0.1
    max_convex_hull: int = 20
    preprocess_mode: str = "off"
    mcts_iterations: int = 20
    mcts_nodes: int = 15
    mcts_max_depth: int = 3
    resolution: int = 1000
    seed: int = 0

    def as_dict(self) -> dict:
        return asdict(self)


def convex_parts(vertices: np.ndarray, faces: np.ndarray,
                 settings: DecompositionSettings = DecompositionSettings()) -> list[trimesh.Trimesh]:
    """Convex pieces whose union approximates the fragment; each is returned as its own convex hull."""
    coacd.set_log_level("error")
    try:
        parts = coacd.run_coacd(coacd.Mesh(np.asarray(vertices, float), np.asarray(faces, np.int64)), **settings.as_dict())
    except Exception as error:  # coacd raises plain RuntimeErrors on degenerate input
        raise ObjectError(f"convex decomposition (coacd) failed: {error}") from error
    hulls = []
    for part_vertices, _ in parts:
        hull = trimesh.Trimesh(np.asarray(part_vertices), process=False).convex_hull
        if hull.volume > 1e-12:
            hulls.append(hull)
    if not hulls:
        raise ObjectError("convex decomposition (coacd) returned no convex part with volume")
    return hulls
