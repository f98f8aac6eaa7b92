"""Setting a piece down for the table to hold (skills/pick/rest.py) and the targets that follow from it
(skills/align/targets.py): the piece lands over the site as it lay, and the other piece comes the whole gap."""
from __future__ import annotations

import numpy as np
import pytest

from skills.align.targets import direction_at, gripper_targets, piece_targets
from skills.pick.rest import YAWS_DEG, rest_poses, rest_yaws

TABLE_Z = 0.0


def _cup(radius=0.04, height=0.05) -> np.ndarray:
    """A cup's points (model frame): its wall and its bottom, the opening up."""
    a = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    wall = [np.column_stack([radius * np.cos(a), radius * np.sin(a), np.full_like(a, z)]) for z in (0.0, height)]
    return np.vstack([*wall, [[0.0, 0.0, 0.0]]])


def test_a_piece_is_set_down_over_the_site_as_it_lay_its_lowest_point_just_above_the_table():
    points = _cup()
    X_WP = np.eye(4)
    X_WP[:3, 3] = [0.1, -0.25, 0.15]  # lifted
    X_WG = np.eye(4)
    X_WG[:3, :3] = np.diag([1.0, -1.0, -1.0])  # top-down on the rim
    X_WG[:3, 3] = [0.14, -0.25, 0.2]
    site = np.array([0.0, 0.02])
    yaws = rest_yaws(np.array([0.0, 0.0, 1.0]), site, np.array([0.0, 0.6]))
    options = rest_poses(X_WG, X_WP, points, site, TABLE_Z, drop_m=0.01, yaws=yaws)
    assert len(options) == len(YAWS_DEG)
    for X, what in options:
        X_after = X @ np.linalg.inv(X_WG) @ X_WP  # the piece moves rigidly with the hand
        placed = points @ X_after[:3, :3].T + X_after[:3, 3]
        assert placed[:, :2].mean(axis=0) == pytest.approx(site, abs=1e-9)
        assert placed[:, 2].min() == pytest.approx(TABLE_Z + 0.01, abs=1e-9)
        assert X_after[:3, 2] == pytest.approx([0.0, 0.0, 1.0], abs=1e-9)  # still upright: turned about z only
        assert "for the table to hold" in what
    assert np.allclose(options[0][0][:3, :3], X_WG[:3, :3])  # a seam facing up: the first as it lay


def test_a_seam_facing_sideways_is_turned_towards_the_other_arm_first():
    seam = np.array([0.0, -0.9, 0.44])  # up and towards -y; the other arm stands at +y
    yaws = rest_yaws(seam, np.zeros(2), np.array([0.0, 0.6]))
    assert sorted(yaws) == sorted(YAWS_DEG) and abs(yaws[0]) == 180  # half a turn: the seam then faces +y
    assert rest_yaws(np.array([0.9, 0.0, 0.44]), np.zeros(2), np.array([0.0, 0.6]))[0] == 90


def test_where_the_table_holds_a_piece_it_stays_at_M_and_the_other_comes_the_whole_gap():
    M = np.eye(4)
    M[:3, 3] = [0.0, 0.0, 0.02]
    d = np.array([0.0, 0.0, 1.0])
    both = piece_targets(M, d, 0.05, ("left", "right"))
    assert both["left"][2, 3] == pytest.approx(-0.03) and both["right"][2, 3] == pytest.approx(0.07)
    rest = piece_targets(M, d, 0.05, ("left", "right"), resting={"left": "piece_0"})
    assert np.allclose(rest["left"], M)
    assert rest["right"][2, 3] == pytest.approx(0.12)  # the same 10 cm between the seams
    grippers = gripper_targets(rest, {"right": np.eye(4)})
    assert set(grippers) == {"right"}  # only the arm that holds a piece gets a target


def test_the_direction_turns_with_the_pose_it_is_carried_to():
    M_from = np.eye(4)
    M_to = np.eye(4)
    M_to[:3, :3] = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # 90 deg about z
    M_to[:3, 3] = [0.3, 0.1, 0.0]  # a translation does not turn it
    assert direction_at(M_from, np.array([1.0, 0.0, 0.0]), M_to) == pytest.approx([0.0, 1.0, 0.0])
