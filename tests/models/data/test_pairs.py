import numpy as np
import pytest
import torch

from models.data.pairs import PairSet, SceneSettings, direction_feasible, make_shape_batch
from models.data.synthetic import synthetic_cut_box_pairs


def test_shape_batch_targets_follow_the_documented_definition():
    pairs = synthetic_cut_box_pairs(6)
    settings = SceneSettings(points_per_part=64, scene_points=256)
    b = make_shape_batch(pairs, np.arange(6), settings, torch.Generator().manual_seed(0))
    # the label is a feasible direction of its pair (checked back in the object frame)
    for i in range(6):
        assert direction_feasible(pairs, i, b.Q[i].double().numpy().T @ b.direction[i].double().numpy())
    # R carries the label onto the robot-to-robot line, towards the side part 2 lies on
    v_world = (b.R_gt @ b.direction.unsqueeze(-1)).squeeze(-1)
    side2 = torch.sign(b.scene[:, 128:, 1].mean(1) - b.scene[:, :128, 1].mean(1))
    assert torch.allclose(v_world, torch.stack([torch.zeros(6), side2, torch.zeros(6)], -1), atol=1e-5)
    # the parts rest on the table, apart, and the target centroid is lifted above them
    assert b.scene[..., 2].min() >= -1e-6
    assert (b.t_gt[:, 2] > b.scene[..., 2].mean(1) + 0.1).all()
    # S is a rotated copy of the object: distances between the parts' centroids are kept
    c1, c2 = pairs.points[:, 0].mean(1), pairs.points[:, 1].mean(1)
    sc = (b.part1.mean(1) - b.part2.mean(1)).norm(dim=-1).numpy()
    np.testing.assert_allclose(sc, np.linalg.norm(c1 - c2, axis=1), atol=0.01)


def test_synthetic_feasibility_is_the_half_space_of_the_cut():
    pairs = synthetic_cut_box_pairs(3, n_dirs=400)
    assert 0.45 < pairs.feasible.mean() < 0.55
    for i in range(3):
        normal = pairs.directions[i][pairs.feasible[i]].mean(0)
        normal /= np.linalg.norm(normal)
        # part 2 lies on the +normal side of part 1
        assert (pairs.points[i, 1].mean(0) - pairs.points[i, 0].mean(0)) @ normal > 0


def test_pair_set_round_trip_and_format_errors(tmp_path):
    pairs = synthetic_cut_box_pairs(2)
    pairs.save(tmp_path / "p.npz")
    again = PairSet.load(tmp_path / "p.npz")
    assert again.names == pairs.names and again.digest() == pairs.digest()
    np.savez(tmp_path / "bad.npz", points=pairs.points, format=np.array("biassemble.pairs"), version=np.array(7))
    with pytest.raises(ValueError, match="bad.npz: format 'biassemble.pairs' version 7"):
        PairSet.load(tmp_path / "bad.npz")
    with pytest.raises(ValueError, match="PairSet.feasible"):
        PairSet(pairs.points, pairs.normals, pairs.directions, pairs.feasible[:, :3, None], pairs.names)
    no_free = pairs.feasible.copy()
    no_free[1] = False
    with pytest.raises(ValueError, match="no feasible direction.*synthetic_cut_box/0/1"):
        PairSet(pairs.points, pairs.normals, pairs.directions, no_free, pairs.names)
