import numpy as np
import pytest

from objects import ObjectError
from objects.placement import DROP_CLEARANCE, initial_poses


def test_one_piece_per_side_random_yaw_small_tilt_resting_above_the_table(statue_asset):
    sides = (np.array([0.1, -0.25]), np.array([0.1, 0.25]))
    yaws = []
    for seed in range(4):
        poses = initial_poses(statue_asset, np.random.default_rng(seed), table_top_z=0.75, sides=sides)
        for pose, piece, side in zip(poses, statue_asset.pieces, sides):
            rotation = pose[:3, :3]
            np.testing.assert_allclose(rotation @ rotation.T, np.eye(3), atol=1e-12)
            tilt = np.degrees(np.arccos(np.clip(rotation[2, 2], -1.0, 1.0)))
            assert tilt <= 5.0 + 1e-9
            com = rotation @ piece.com + pose[:3, 3]
            np.testing.assert_allclose(com[:2], side, atol=1e-12)
            points = np.vstack([piece.mesh().vertices] + [h.vertices for h in piece.collision_meshes()])
            lowest = (points @ rotation.T + pose[:3, 3])[:, 2].min()
            assert lowest == pytest.approx(0.75 + DROP_CLEARANCE, abs=1e-12)
            yaws.append(np.arctan2(rotation[1, 0], rotation[0, 0]))
    assert np.ptp(yaws) > 1.0


def test_needs_two_sides(statue_asset):
    with pytest.raises(ObjectError, match="two side points"):
        initial_poses(statue_asset, np.random.default_rng(0), table_top_z=0.0, sides=(np.zeros(2),))
