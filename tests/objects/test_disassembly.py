import numpy as np
import pytest

from objects import ObjectError
from objects.disassembly import feasible_directions, sample_alignment_pose, sphere_directions


def test_flat_cut_cylinder_frees_the_cut_normal_and_blocks_its_opposite(cut_cylinder_asset):
    top = 1  # piece_files order: bottom, top; the cut normal points from bottom to top (+z)
    probe = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [0.3, 0.0, 1.0], [0.0, 0.3, -1.0]])
    gt = feasible_directions(cut_cylinder_asset, moving=top, directions=probe)
    assert gt.feasible.tolist() == [True, False, True, False]
    sampled = feasible_directions(cut_cylinder_asset, moving=top, n_dirs=200)
    assert np.all(sampled.feasible_directions[:, 2] > -0.05)
    assert 0.4 < sampled.fraction < 0.6  # a flat cut frees one hemisphere
    assert sampled.central_direction()[2] > 0.9
    bottom = feasible_directions(cut_cylinder_asset, moving=0, directions=probe)
    assert bottom.feasible.tolist() == [False, True, False, True]


def test_rough_seam_restricts_the_free_directions(statue_asset):
    gt = feasible_directions(statue_asset, moving=1, n_dirs=200)
    assert 0.0 < gt.fraction < 0.5
    d = gt.central_direction()
    towards = statue_asset.pieces[1].com - statue_asset.pieces[0].com
    assert d @ towards > 0  # the free cone points away from the fixed piece
    assert not feasible_directions(statue_asset, moving=1, directions=-d[None]).feasible[0]


def test_directions_are_unit_and_reproducible():
    a, b = sphere_directions(100, seed=3), sphere_directions(100, seed=3)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_allclose(np.linalg.norm(a, axis=1), 1.0)
    assert np.abs(a.mean(0)).max() < 0.05


def test_bad_piece_index(statue_asset):
    with pytest.raises(ObjectError, match="moving piece index 5"):
        feasible_directions(statue_asset, moving=5)


def test_alignment_pose_points_the_separation_between_the_robots(statue_asset):
    rng = np.random.default_rng(0)
    direction = np.array([1.0, 0.2, 0.3])
    for _ in range(5):
        pose = sample_alignment_pose(statue_asset, rng, direction=direction, lift=0.25, separation=0.08)
        assert abs(pose.direction[1]) > 0.8
        np.testing.assert_allclose(pose.direction, pose.object_pose[:3, :3] @ direction / np.linalg.norm(direction))
        assert pose.object_pose[2, 3] == pytest.approx(0.25)
        gap = pose.piece_poses[1][:3, 3] - pose.piece_poses[0][:3, 3]
        np.testing.assert_allclose(gap, 0.16 * pose.direction, atol=1e-12)
        np.testing.assert_allclose(pose.piece_poses[0][:3, :3], pose.object_pose[:3, :3])
        tilt = np.degrees(np.arccos(np.clip(pose.object_pose[2, 2], -1, 1)))
        assert tilt <= 45.0 * np.sqrt(2) + 1e-9


def test_alignment_fails_clearly_when_no_allowed_rotation_can_align(statue_asset):
    vertical = np.array([0.0, 0.0, 1.0])  # +-45 deg about horizontal axes tilts it at most to |y| = 0.71
    with pytest.raises(ObjectError, match="no rotation within"):
        sample_alignment_pose(statue_asset, np.random.default_rng(0), direction=vertical)
