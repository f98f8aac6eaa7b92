import torch

from models.encoders.pointnet2 import (PointNet2Config, PointNet2Encoder, SamplingConfig, ball_query,
                                       build_hierarchy, farthest_point_sample, transform_hierarchy)
from models.geometry import random_rotations


def _reference_fps(x: torch.Tensor, n: int) -> list[int]:
    chosen = [0]
    d = ((x - x[0]) ** 2).sum(-1)
    for _ in range(n - 1):
        i = int(d.argmax())
        chosen.append(i)
        d = torch.minimum(d, ((x - x[i]) ** 2).sum(-1))
    return chosen


def test_fps_matches_the_textbook_loop_and_spreads_points():
    x = torch.rand(2, 300, 3, generator=torch.Generator().manual_seed(0))
    idx = farthest_point_sample(x, 40)
    for b in range(2):
        assert idx[b].tolist() == _reference_fps(x[b], 40)
        assert len(set(idx[b].tolist())) == 40


def test_ball_query_stays_inside_the_radius():
    x = torch.rand(1, 500, 3, generator=torch.Generator().manual_seed(1))
    centres = x[:, :20]
    groups = ball_query(x, centres, 0.15, 16)
    members = x[0][groups[0]]  # (20, 16, 3)
    assert ((members - centres[0].unsqueeze(1)).norm(dim=-1) <= 0.15 + 1e-6).all()
    assert (groups[0] == torch.arange(20).unsqueeze(1)).any(1).all()  # each centre is in its own ball


def test_hierarchy_of_a_moved_cloud_is_the_moved_hierarchy():
    cfg = SamplingConfig(npoints=(64, 16), radii=(0.2, 0.5), nsample=8)
    x = torch.rand(1, 256, 3, generator=torch.Generator().manual_seed(2)).double()
    R, t = random_rotations(1, dtype=torch.float64), torch.tensor([[0.3, -0.1, 0.5]], dtype=torch.float64)
    moved = transform_hierarchy(build_hierarchy(x, cfg), R, t)
    direct = build_hierarchy(x @ R[0].T + t, cfg)
    for a, b in zip(moved.levels, direct.levels):
        assert torch.equal(a.groups, b.groups)
        assert (a.xyz - b.xyz).abs().max() < 1e-9


def test_encoder_shapes_global_and_per_point():
    cfg = PointNet2Config(sampling=SamplingConfig(npoints=(64, 16), radii=(0.2, 0.5), nsample=8), in_features=2,
                          widths=(16, 32), global_width=24, point_width=20)
    enc = PointNet2Encoder(cfg, segmentation=True)
    x = torch.rand(3, 200, 3)
    h = build_hierarchy(x, cfg.sampling)
    points, g = enc.point_features(h, torch.rand(3, 200, 2))
    assert points.shape == (3, 200, 20) and g.shape == (3, 24)
    assert enc.global_feature(h, torch.rand(3, 200, 2)).shape == (3, 24)
