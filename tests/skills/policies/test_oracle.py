"""The oracle's squeeze measure: pads on faces normal to the finger line score 1, on slanted faces less
(the closing fingers would turn the piece there)."""
from __future__ import annotations

import numpy as np
import trimesh

from skills.geometry import sample_surface
from skills.policies.oracle import OraclePolicy


def _squeeze_of_box(turn_deg: float) -> float:
    box = trimesh.creation.box(extents=(0.04, 0.04, 0.04))
    points, normals = sample_surface(box, 20000, np.random.default_rng(0))
    a = np.radians(turn_deg)
    finger_line = np.array([np.cos(a), np.sin(a), 0.0])  # the gripper's y axis, across the box
    y = points @ finger_line
    near = np.abs(points @ np.array([-np.sin(a), np.cos(a), 0.0])) <= 0.01  # under the 2 cm wide pads
    near &= np.abs(points[:, 2]) <= 0.012
    return OraclePolicy._squeeze(y[near], np.abs(normals[near] @ finger_line), y[near].min(), y[near].max())


def test_square_pads_score_one_slanted_less():
    assert _squeeze_of_box(0.0) > 0.99
    assert 0.6 < _squeeze_of_box(40.0) < 0.85
