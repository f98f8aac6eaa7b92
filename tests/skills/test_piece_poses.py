"""Where a held piece lies (skills/piece_poses.py): a registration of the camera's view is taken only where it
fits and leaves the closed fingers on the piece."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import trimesh

from perception.observation import PartCloud
from skills.geometry import sample_surface, translated
from skills.piece_poses import in_grip, register_held


@pytest.fixture
def holding(cell):
    """The cell with the left hand closed to 4 cm on a 4 cm cube (the piece's model frame at its centre), at
    the arm's start pose."""
    cube = trimesh.creation.box(extents=(0.04, 0.04, 0.04))
    points, normals = sample_surface(cube, 2000, np.random.default_rng(0))
    measured = cell.robot.measured["left"]
    cell.robot.measured["left"] = replace(measured, gripper_width=0.04)
    saved = dict(cell.task.imaginary_points), dict(cell.task.imaginary_normals)
    cell.task.imaginary_points["cube"], cell.task.imaginary_normals["cube"] = points, normals
    yield cell, points, normals
    cell.robot.measured["left"] = measured
    cell.task.imaginary_points.clear(), cell.task.imaginary_normals.clear()
    cell.task.imaginary_points.update(saved[0]), cell.task.imaginary_normals.update(saved[1])


def test_a_piece_between_the_fingers_is_in_the_grip_one_beside_the_hand_is_not(holding):
    cell, _, _ = holding
    X_tcp = cell.tcp_pose("left")
    assert in_grip(cell, "left", "cube", X_tcp)
    assert in_grip(cell, "left", "cube", translated(X_tcp, np.array([0.0, 0.0, 0.02])))  # 2 cm up the fingers
    assert not in_grip(cell, "left", "cube", translated(X_tcp, np.array([0.0, 0.0, 0.27])))  # 27 cm off
    assert not in_grip(cell, "left", "cube", translated(X_tcp, np.array([0.1, 0.0, 0.0])))  # beside the pads


def test_the_view_of_a_held_piece_that_fits_gives_its_pose(holding):
    cell, points, normals = holding
    X_true = translated(cell.tcp_pose("left"), np.array([0.0, 0.0, 0.01]))
    seen = PartCloud(points @ X_true[:3, :3].T + X_true[:3, 3], normals @ X_true[:3, :3].T)
    X_WP, fit = register_held(cell, "left", "cube", seen, cell.tcp_pose("left"), 0.006)
    assert X_WP is not None, fit
    assert np.linalg.norm(X_WP[:3, 3] - X_true[:3, 3]) < 0.003
