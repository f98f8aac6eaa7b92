import math

import torch

from models.geometry import (geodesic_angle, geodesic_loss, gripper_orientation_6d, gripper_rotation,
                             minimal_rotation, random_rotations, rotation_from_6d, rotation_to_6d)


def _rot_z(theta: float) -> torch.Tensor:
    c, s = math.cos(theta), math.sin(theta)
    return torch.tensor([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def test_6d_gives_orthonormal_right_handed_matrices():
    d6 = torch.randn(1000, 6, generator=torch.Generator().manual_seed(0)) * 3.0
    R = rotation_from_6d(d6)
    eye = torch.eye(3).expand(1000, 3, 3)
    assert (R.transpose(1, 2) @ R - eye).abs().max() < 1e-5
    assert (torch.linalg.det(R) - 1.0).abs().max() < 1e-5


def test_6d_round_trip_and_gripper_convention():
    R = random_rotations(50, torch.Generator().manual_seed(1))
    assert (rotation_from_6d(rotation_to_6d(R)) - R).abs().max() < 1e-5
    assert (gripper_rotation(gripper_orientation_6d(R)) - R).abs().max() < 1e-5
    G = gripper_rotation(torch.tensor([0.0, 0.0, -2.0, 1.0, 0.0, 0.3]))
    assert torch.allclose(G[:, 2], torch.tensor([0.0, 0.0, -1.0]))  # z = approach
    assert torch.allclose(G[:, 0], torch.tensor([1.0, 0.0, 0.0]))  # x orthogonalised


def test_geodesic_on_known_rotations():
    for theta in (0.1, 0.5, math.pi / 2, 2.5):
        assert abs(float(geodesic_angle(torch.eye(3), _rot_z(theta))) - theta) < 1e-3
    R = random_rotations(8, torch.Generator().manual_seed(2))
    assert float(geodesic_loss(R, R)) < 1e-2  # clamp keeps the gradient finite at zero
    a, b = R, R @ _rot_z(0.7)
    assert abs(float(geodesic_loss(a, b)) - 0.7) < 1e-3
    assert abs(float(geodesic_angle(a[0], b[0])) - float(geodesic_angle(b[0], a[0]))) < 1e-6


def test_minimal_rotation_maps_a_to_b_including_antiparallel():
    g = torch.Generator().manual_seed(3)
    a = torch.nn.functional.normalize(torch.randn(20, 3, generator=g), dim=-1)
    b = torch.nn.functional.normalize(torch.randn(20, 3, generator=g), dim=-1)
    b[0] = -a[0]
    R = minimal_rotation(a, b)
    assert ((R @ a.unsqueeze(-1)).squeeze(-1) - b).abs().max() < 1e-5
    assert (R.transpose(1, 2) @ R - torch.eye(3)).abs().max() < 1e-5
    angles = geodesic_angle(torch.eye(3).expand(20, 3, 3), R)
    assert (angles[1:] - torch.acos((a[1:] * b[1:]).sum(-1))).abs().max() < 1e-3  # smallest angle
