"""What perception hands to policies: per-part clouds in the world frame, and the imaginary shape."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class PartCloud:
    points: np.ndarray  # (N, 3) world frame, metres
    normals: np.ndarray  # (N, 3) unit, pointing out of the surface


@dataclass(frozen=True)
class Observation:
    parts: dict[str, PartCloud]  # part name -> its observed (partial) cloud
    scene: np.ndarray  # (M, 3) merged scene cloud, world frame
    time: float
    # The imaginary assembled shape: each part's complete points in their assembled relative pose,
    # expressed in an arbitrary frame (PAPER.md "imaginary assembled shape S").
    imaginary: dict[str, np.ndarray] = field(default_factory=dict)
    # Where each part's imaginary-shape frame lies in the world (4x4), if registration placed it (the
    # camera-based skills add it; skills/piece_poses.py): the complete piece, not just its seen side.
    poses: dict[str, np.ndarray] = field(default_factory=dict)
