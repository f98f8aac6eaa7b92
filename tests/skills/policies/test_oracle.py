"""The oracle's squeeze measure: pads on faces normal to the finger line score 1, on slanted faces less
(the closing fingers would turn the piece there)."""
from __future__ import annotations

import numpy as np
import trimesh

from skills.geometry import sample_surface
from skills.policies.oracle import OraclePolicy, solid_between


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


def _grasp_across_y(x: float) -> np.ndarray:
    """A top-down grasp at (x, 0), the fingers closing along world y."""
    X = np.eye(4)
    X[:3, :3] = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])
    X[:3, 3] = [x, 0.0, 0.0]
    return X


def test_a_grasp_across_a_hollow_is_not_solid_a_wall_pinch_and_a_block_are():
    outer = trimesh.creation.box(extents=(0.06, 0.06, 0.04))
    inner = trimesh.creation.box(extents=(0.05, 0.05, 0.06))
    shell = outer.difference(inner)  # a square tube, 5 mm walls: the hollow runs along z
    assert shell.is_watertight
    X_WP = np.eye(4)
    assert not solid_between(shell, X_WP, _grasp_across_y(0.0), (-0.03, 0.03))  # both walls, the hollow between
    assert solid_between(shell, X_WP, _grasp_across_y(0.0), (0.025, 0.03))  # one wall, pinched
    block = trimesh.creation.box(extents=(0.06, 0.06, 0.04))
    assert solid_between(block, X_WP, _grasp_across_y(0.0), (-0.03, 0.03))
