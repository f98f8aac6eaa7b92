"""Rotation helpers shared by the predictors: the 6D representation (Zhou et al. 2019), the geodesic
loss, random and minimal rotations. Points are row vectors: a rotation R acts as `x @ R.T`."""
from __future__ import annotations

import torch
import torch.nn.functional as F


def rotation_from_6d(d6: torch.Tensor) -> torch.Tensor:
    """(..., 6) -> (..., 3, 3): the first two columns of R, Gram-Schmidt orthonormalised."""
    a, b = d6[..., :3], d6[..., 3:]
    c0 = F.normalize(a, dim=-1)
    c1 = F.normalize(b - (c0 * b).sum(-1, keepdim=True) * c0, dim=-1)
    c2 = torch.cross(c0, c1, dim=-1)
    return torch.stack([c0, c1, c2], dim=-1)


def rotation_to_6d(R: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) -> (..., 6): the first two columns."""
    return torch.cat([R[..., :, 0], R[..., :, 1]], dim=-1)


def gripper_rotation(orient6: torch.Tensor) -> torch.Tensor:
    """A gripper orientation stored as (approach axis, x axis) -> its rotation (columns x, y, z) with
    z = approach, x orthogonalised against it, y = z cross x (the frame `models.plan.GraspPose` uses)."""
    z = F.normalize(orient6[..., :3], dim=-1)
    xa = orient6[..., 3:]
    x = F.normalize(xa - (z * xa).sum(-1, keepdim=True) * z, dim=-1)
    y = torch.cross(z, x, dim=-1)
    return torch.stack([x, y, z], dim=-1)


def gripper_orientation_6d(R: torch.Tensor) -> torch.Tensor:
    """Inverse of `gripper_rotation`: (..., 3, 3) -> (approach, x axis)."""
    return torch.cat([R[..., :, 2], R[..., :, 0]], dim=-1)


def geodesic_angle(R1: torch.Tensor, R2: torch.Tensor, eps: float = 1e-12) -> torch.Tensor:
    """The angle (rad) of R1^T R2, per pair, as atan2(sin, cos): unlike acos of the trace its gradient
    stays bounded near 0 and 180 degrees (2 sin = |vee(R - R^T)|, 2 cos = trace - 1)."""
    D = R1.transpose(-1, -2) @ R2
    two_cos = D.diagonal(dim1=-2, dim2=-1).sum(-1) - 1.0
    vee = torch.stack([D[..., 2, 1] - D[..., 1, 2], D[..., 0, 2] - D[..., 2, 0], D[..., 1, 0] - D[..., 0, 1]], -1)
    two_sin = (vee.pow(2).sum(-1) + eps).sqrt()
    return torch.atan2(two_sin, two_cos)


def geodesic_loss(R1: torch.Tensor, R2: torch.Tensor) -> torch.Tensor:
    return geodesic_angle(R1, R2).mean()


def random_rotations(n: int, generator: torch.Generator | None = None,
                     dtype: torch.dtype = torch.float32) -> torch.Tensor:
    """Uniform on SO(3): normalised Gaussian quaternions."""
    q = F.normalize(torch.randn(n, 4, generator=generator, dtype=dtype), dim=-1)
    w, x, y, z = q.unbind(-1)
    return torch.stack([
        1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
        2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
        2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y),
    ], dim=-1).reshape(n, 3, 3)


def minimal_rotation(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """(..., 3) unit vectors -> the smallest rotation R with R a = b (Rodrigues). Antiparallel pairs
    rotate by pi about an axis orthogonal to a."""
    a = F.normalize(a, dim=-1)
    b = F.normalize(b, dim=-1)
    v = torch.cross(a, b, dim=-1)
    c = (a * b).sum(-1)
    anti = c < -1.0 + 1e-6
    if anti.any():
        helper = torch.where((a[..., :1].abs() < 0.9), torch.tensor([1.0, 0.0, 0.0], dtype=a.dtype, device=a.device),
                             torch.tensor([0.0, 1.0, 0.0], dtype=a.dtype, device=a.device))
        axis = F.normalize(torch.cross(a, helper, dim=-1), dim=-1)
        v = torch.where(anti[..., None], axis, v)
    K = torch.zeros(*a.shape[:-1], 3, 3, dtype=a.dtype, device=a.device)
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    K = K - K.transpose(-1, -2)
    eye = torch.eye(3, dtype=a.dtype, device=a.device).expand_as(K)
    # 1/(1+c) is singular at c=-1; there R = I + 2 K_axis^2 (a rotation by pi).
    scale = torch.where(anti, torch.full_like(c, 2.0), 1.0 / (1.0 + c).clamp_min(1e-12))
    return eye + torch.where(anti[..., None, None], torch.zeros_like(K), K) + (K @ K) * scale[..., None, None]
