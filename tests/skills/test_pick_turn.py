"""Turning a piece seam-down (skills/pick/turn.py): which way a piece faces its seam, and where the hand
sets it down."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from skills.hand import HAND_CORNERS
from skills.pick.turn import HAND_CLEARANCE_M, MAX_HAND_UP, placements, seam_direction, seam_off_down_deg

TABLE_Z = 0.0


def _box(half=(0.03, 0.02, 0.025)) -> np.ndarray:
    """A box piece's points (model frame), centred at the origin."""
    axes = [np.linspace(-h, h, 5) for h in half]
    return np.array(np.meshgrid(*axes, indexing="ij")).reshape(3, -1).T


def _top_down(at: np.ndarray) -> np.ndarray:
    X = np.eye(4)
    X[:3, :3] = np.column_stack([[1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]])
    X[:3, 3] = at
    return X


def _on_table(half_z=0.025) -> np.ndarray:
    X = np.eye(4)
    X[2, 3] = TABLE_Z + half_z
    return X


def test_the_first_arms_piece_faces_its_seam_along_the_direction_the_second_against_it():
    plan = SimpleNamespace(alignment=np.eye(4), disassembly_dir=np.array([0.0, 1.0, 0.0]))
    X_WP = np.eye(4)
    X_WP[:3, :3] = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # turned 90 deg about z
    assert np.allclose(seam_direction(plan, ("left", "right"), "left", X_WP), [-1.0, 0.0, 0.0])
    assert np.allclose(seam_direction(plan, ("left", "right"), "right", X_WP), [1.0, 0.0, 0.0])
    assert seam_off_down_deg(np.array([0.0, 0.0, -1.0])) == pytest.approx(0.0)
    assert seam_off_down_deg(np.array([1.0, 0.0, 0.0])) == pytest.approx(90.0)


def test_a_piece_with_its_seam_sideways_is_set_down_seam_down_just_above_the_table():
    points, X_WP = _box(), _on_table()
    grasp = _top_down(np.array([0.0, 0.0, 0.04]))
    seam = np.array([1.0, 0.0, 0.0])
    options = placements(grasp, X_WP, points, seam, TABLE_Z, drop_m=0.01, max_drop_m=0.03)
    assert options
    best = options[0]
    assert best.seam_off_down_deg < 1.0 and best.turn_deg == pytest.approx(90.0, abs=1.0)
    # the piece moves rigidly with the hand: where it is when the hand lets go
    X_after = best.X_WG @ np.linalg.inv(grasp) @ X_WP
    lowest = float((points @ X_after[:3, :3].T + X_after[:3, 3])[:, 2].min())
    assert lowest == pytest.approx(TABLE_Z + best.drop_m, abs=1e-6) and best.drop_m <= 0.03
    assert (X_after[:3, :3] @ np.array([1.0, 0.0, 0.0]))[2] == pytest.approx(-1.0, abs=1e-6)  # seam down
    for option in options:
        hand = HAND_CORNERS @ option.X_WG[:3, :3].T + option.X_WG[:3, 3]
        assert hand[:, 2].min() >= TABLE_Z + HAND_CLEARANCE_M - 1e-9
        assert option.X_WG[2, 2] <= MAX_HAND_UP
    ranks = [round(o.seam_off_down_deg / 15) for o in options]
    assert ranks == sorted(ranks)  # the turns closest to seam-down first


def test_a_top_down_grasp_cannot_turn_a_seam_up_piece_over():
    """Its hand would end below the piece, pointing up; turned part of the way, the piece tips back."""
    options = placements(_top_down(np.array([0.0, 0.0, 0.04])), _on_table(), _box(), np.array([0.0, 0.0, 1.0]),
                         TABLE_Z, drop_m=0.01, max_drop_m=0.03, max_off_deg=60.0)
    assert options == []
