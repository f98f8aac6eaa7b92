"""The way to a grasp (skills/pick/approach.py): the joint-space motion to the hover pose is checked against
the pieces the plan saw, and goes by a via point above the hover pose where it would pass through one."""
from __future__ import annotations

import numpy as np

from skills.geometry import translated
from skills.motion import solve_ik_within_limits
from skills.pick.approach import VIA_RISES_M, passes_pieces, via_above_hover
from skills.hand import FINGER_OPEN_HALF


def _hover(cell) -> np.ndarray:
    """Joints of a top-down hover pose 22 cm over the table, off to the side of the left arm's start pose."""
    X = np.eye(4)
    X[:3, :3] = np.diag([1.0, -1.0, -1.0])  # approach straight down
    X[:3, 3] = [0.2, -0.25, 0.22]
    q = solve_ik_within_limits(cell, "left", X, cell.state("left").q)
    assert q is not None
    return q


def _cube_around(centre: np.ndarray, half: float = 0.03, n: int = 6) -> np.ndarray:
    axis = np.linspace(-half, half, n)
    return centre + np.stack(np.meshgrid(axis, axis, axis), axis=-1).reshape(-1, 3)


def test_a_piece_on_the_straight_way_is_passed_by_a_via_point_above_the_hover_pose(cell):
    q0, q_hover = cell.state("left").q, _hover(cell)
    middle = cell.kinematics.tcp_pose("left", q0 + 0.5 * (q_hover - q0))[:3, 3]
    piece = _cube_around(middle)
    assert passes_pieces(cell, "left", q0, q_hover, piece, FINGER_OPEN_HALF)
    via = via_above_hover(cell, "left", q0, q_hover, piece, FINGER_OPEN_HALF)
    assert via is not None
    assert not passes_pieces(cell, "left", q0, via, piece, FINGER_OPEN_HALF)
    assert not passes_pieces(cell, "left", via, q_hover, piece, FINGER_OPEN_HALF)
    X_hover, X_via = cell.kinematics.tcp_pose("left", q_hover), cell.kinematics.tcp_pose("left", via)
    rise = X_via[2, 3] - X_hover[2, 3]
    assert any(abs(rise - r) < 1e-3 for r in VIA_RISES_M)
    assert np.allclose(translated(X_hover, np.array([0.0, 0.0, rise]))[:3, 3], X_via[:3, 3], atol=1e-3)


def test_a_clear_way_goes_straight(cell):
    q0, q_hover = cell.state("left").q, _hover(cell)
    far = _cube_around(np.array([-0.3, 0.5, 0.05]))  # on the other arm's side, at the table
    assert not passes_pieces(cell, "left", q0, q_hover, far, FINGER_OPEN_HALF)
    assert via_above_hover(cell, "left", q0, q_hover, far, FINGER_OPEN_HALF) is None
    assert via_above_hover(cell, "left", q0, q_hover, np.zeros((0, 3)), FINGER_OPEN_HALF) is None
