import torch

from models.encoders.vn_dgcnn import VNDGCNN, VNDGCNNConfig, knn
from models.geometry import random_rotations


def test_equivariant_features_rotate_and_invariant_features_do_not():
    torch.manual_seed(0)
    for config in (VNDGCNNConfig(), VNDGCNNConfig(k=8, channels=8, layers=2, out_channels=32, dynamic_graph=True)):
        net = VNDGCNN(config).eval()
        pts = torch.randn(2, 256, 3) * 0.5
        R = random_rotations(3, torch.Generator().manual_seed(1))
        with torch.no_grad():
            e, inv = net(pts)
            for r in R:
                e_rot, inv_rot = net(pts @ r.T)
                assert (e_rot - r @ e).abs().max() < 1e-4
                assert (inv_rot - inv).abs().max() < 1e-4
        assert e.shape == (2, 3, config.out_channels) and inv.shape == (2, config.out_channels, config.out_channels)
        assert e.abs().max() > 1e-3  # not trivially zero


def test_knn_matches_brute_force():
    x = torch.randn(1, 50, 3)
    idx = knn(x, 5)
    ref = torch.cdist(x, x).topk(5, largest=False).indices
    assert torch.equal(idx.sort(-1).values, ref.sort(-1).values)
