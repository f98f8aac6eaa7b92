import torch

from models.geometry import random_rotations
from models.layers.vn import VNLeakyReLU, VNLinearLeakyReLU, vn_invariant_gram


def test_vn_layers_commute_with_rotation():
    torch.manual_seed(0)
    layer = torch.nn.Sequential(VNLinearLeakyReLU(5, 7), VNLeakyReLU(7, 0.0))
    x = torch.randn(4, 10, 3, 5)
    R = random_rotations(1)[0]
    assert (layer(R @ x) - R @ layer(x)).abs().max() < 1e-5


def test_vn_relu_removes_the_component_against_the_direction():
    relu = VNLeakyReLU(1, negative_slope=0.0)
    with torch.no_grad():
        relu.direction.map.weight.fill_(1.0)  # d = x: never negative, identity
    x = torch.randn(6, 3, 1)
    assert torch.allclose(relu(x), x)
    with torch.no_grad():
        relu.direction.map.weight.fill_(-1.0)  # d = -x: dot < 0, the whole vector is removed
    assert relu(x).abs().max() < 1e-5


def test_gram_is_invariant():
    x = torch.randn(2, 3, 9)
    R = random_rotations(1)[0]
    assert (vn_invariant_gram(R @ x) - vn_invariant_gram(x)).abs().max() < 1e-5
