"""PointNet++ (single-scale grouping) in plain torch: farthest point sampling, ball query, set
abstraction and feature propagation, vectorised over points (the only loop is FPS's, over the
samples it picks, as the algorithm demands). Runs wherever torch runs; no compiled ops.

The sampling (FPS indices and ball-query groups) depends only on the coordinates, so it is computed
once per cloud as a `Hierarchy` and may be shared by every encoder with the same sampling config."""
from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn


@dataclass(frozen=True)
class SamplingConfig:
    # CPU defaults (the reference: 1024/256/64/16 points, radii 0.1/0.2/0.4/0.8 in its scaled scene)
    npoints: tuple[int, ...] = (256, 64, 16)
    radii: tuple[float, ...] = (0.025, 0.06, 0.15)  # metres, for objects of 10-30 cm
    nsample: int = 32

    def __post_init__(self) -> None:
        if len(self.npoints) != len(self.radii):
            raise ValueError(f"SamplingConfig: {len(self.npoints)} npoints but {len(self.radii)} radii")


@dataclass(frozen=True)
class PointNet2Config:
    sampling: SamplingConfig = SamplingConfig()
    in_features: int = 0  # per-point features besides xyz
    widths: tuple[int, ...] = (64, 128, 128)  # output width of each set abstraction
    global_width: int = 128
    point_width: int = 128  # per-point output width of the segmentation variant


def farthest_point_sample(xyz: torch.Tensor, n: int) -> torch.Tensor:
    """xyz (B, N, 3) -> (B, n) indices, starting from point 0 (deterministic). Coordinates are kept as
    three contiguous (B, N) rows: elementwise updates beat a batched mat-vec for this shape."""
    B, N, _ = xyz.shape
    if n > N:
        raise ValueError(f"farthest_point_sample: asked for {n} of {N} points")
    x0, x1, x2 = (c.contiguous() for c in xyz.unbind(-1))
    idx = torch.zeros(B, n, dtype=torch.long, device=xyz.device)
    dist = torch.full((B, N), float("inf"), dtype=xyz.dtype, device=xyz.device)
    far = torch.zeros(B, 1, dtype=torch.long, device=xyz.device)
    for i in range(n):
        idx[:, i] = far[:, 0]
        d = (x0 - x0.gather(1, far)).square_() + (x1 - x1.gather(1, far)).square_() \
            + (x2 - x2.gather(1, far)).square_()
        torch.minimum(dist, d, out=dist)
        far = dist.argmax(-1, keepdim=True)
    return idx


def ball_query(xyz: torch.Tensor, centres: torch.Tensor, radius: float, k: int) -> torch.Tensor:
    """The first k points (by index) within `radius` of each centre; groups with fewer repeat their
    first member (the centre itself is always in its own ball). -> (B, S, k) indices."""
    N = xyz.shape[1]
    d = torch.cdist(centres, xyz)  # (B, S, N)
    order = torch.arange(N, device=xyz.device).expand_as(d)
    key = torch.where(d <= radius, order, torch.full_like(order, N))
    k_eff = min(k, N)
    first = key.topk(k_eff, dim=-1, largest=False, sorted=True).values  # (B, S, k)
    return torch.where(first == N, first[..., :1], first)


def gather_points(x: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
    """x (B, N, C), idx (B, ...) -> (B, ..., C)."""
    B = x.shape[0]
    flat = idx.reshape(B, -1)
    out = torch.gather(x, 1, flat.unsqueeze(-1).expand(-1, -1, x.shape[-1]))
    return out.reshape(*idx.shape, x.shape[-1])


@dataclass(frozen=True)
class Level:
    xyz: torch.Tensor  # (B, S, 3) sampled centres
    groups: torch.Tensor  # (B, S, k) indices into the previous level's points


@dataclass(frozen=True)
class Hierarchy:
    xyz: torch.Tensor  # (B, N, 3) the input cloud
    levels: tuple[Level, ...]


def build_hierarchy(xyz: torch.Tensor, config: SamplingConfig) -> Hierarchy:
    levels = []
    current = xyz
    for npoint, radius in zip(config.npoints, config.radii):
        centres = gather_points(current, farthest_point_sample(current, npoint))
        levels.append(Level(centres, ball_query(current, centres, radius, config.nsample)))
        current = centres
    return Hierarchy(xyz, tuple(levels))


def slice_hierarchy(h: Hierarchy, start: int, stop: int) -> Hierarchy:
    """Batch elements start..stop-1."""
    return Hierarchy(h.xyz[start:stop], tuple(Level(lv.xyz[start:stop], lv.groups[start:stop]) for lv in h.levels))


def split_hierarchy(h: Hierarchy) -> list[Hierarchy]:
    """One Hierarchy per batch element."""
    return [slice_hierarchy(h, i, i + 1) for i in range(h.xyz.shape[0])]


def transform_hierarchy(h: Hierarchy, R: torch.Tensor, t: torch.Tensor) -> Hierarchy:
    """The hierarchy of the rigidly moved cloud `xyz @ R.T + t`: FPS and ball query depend on distances
    only, so the indices stay and only the coordinates move. R (B, 3, 3), t (B, 3)."""
    def move(x: torch.Tensor) -> torch.Tensor:
        return x @ R.transpose(-1, -2) + t.unsqueeze(1)
    return Hierarchy(move(h.xyz), tuple(Level(move(lv.xyz), lv.groups) for lv in h.levels))


def shared_mlp(widths: list[int]) -> nn.Sequential:
    layers: list[nn.Module] = []
    for a, b in zip(widths[:-1], widths[1:]):
        layers += [nn.Linear(a, b), nn.ReLU()]
    return nn.Sequential(*layers)


class SetAbstraction(nn.Module):
    """Groups each centre's ball (coordinates relative to the centre, scaled by 1/radius, plus the
    members' features), runs a shared MLP and max-pools over the ball."""

    def __init__(self, in_features: int, width: int, radius: float):
        super().__init__()
        self.radius = radius
        self.mlp = shared_mlp([3 + in_features, width // 2, width // 2, width])

    def forward(self, xyz: torch.Tensor, feats: torch.Tensor | None, level: Level) -> torch.Tensor:
        rel = (gather_points(xyz, level.groups) - level.xyz.unsqueeze(2)) / self.radius
        grouped = rel if feats is None else torch.cat([rel, gather_points(feats, level.groups)], -1)
        return self.mlp(grouped).amax(2)  # (B, S, width)


class FeaturePropagation(nn.Module):
    """Inverse-distance interpolation from the 3 nearest coarse points, concatenated with the fine
    level's own features, then a shared MLP."""

    def __init__(self, in_features: int, width: int):
        super().__init__()
        self.mlp = shared_mlp([in_features, width, width])

    def forward(self, fine_xyz: torch.Tensor, coarse_xyz: torch.Tensor, fine_feats: torch.Tensor | None,
                coarse_feats: torch.Tensor) -> torch.Tensor:
        d, idx = torch.cdist(fine_xyz, coarse_xyz).topk(min(3, coarse_xyz.shape[1]), dim=-1, largest=False)
        w = 1.0 / (d + 1e-8)
        w = w / w.sum(-1, keepdim=True)
        interp = (gather_points(coarse_feats, idx) * w.unsqueeze(-1)).sum(2)
        x = interp if fine_feats is None else torch.cat([interp, fine_feats], -1)
        return self.mlp(x)


class PointNet2Encoder(nn.Module):
    """`global_feature`: SA levels then a group-all MLP + max pool -> (B, global_width).
    `point_features`: SA levels then FP back to every input point -> (B, N, point_width)."""

    def __init__(self, config: PointNet2Config, segmentation: bool = False):
        super().__init__()
        self.config = config
        s = config.sampling
        ins = [config.in_features] + list(config.widths[:-1])
        self.sa = nn.ModuleList([SetAbstraction(i, w, r) for i, w, r in zip(ins, config.widths, s.radii)])
        self.global_mlp = shared_mlp([3 + config.widths[-1], config.global_width, config.global_width])
        self.segmentation = segmentation
        if segmentation:
            # FP from the deepest level (+ the global feature) back up to the input points.
            fine = [config.in_features] + list(config.widths[:-1])
            coarse = [config.widths[-1] + config.global_width] + [config.point_width] * (len(fine) - 1)
            self.fp = nn.ModuleList([FeaturePropagation(c + f, config.point_width)
                                     for c, f in zip(coarse, reversed(fine))])

    def _levels(self, hierarchy: Hierarchy, feats: torch.Tensor | None) -> list[torch.Tensor | None]:
        outs: list[torch.Tensor | None] = [feats]
        xyz = hierarchy.xyz
        for sa, level in zip(self.sa, hierarchy.levels):
            feats = sa(xyz, feats, level)
            outs.append(feats)
            xyz = level.xyz
        return outs

    def _global(self, hierarchy: Hierarchy, deepest: torch.Tensor) -> torch.Tensor:
        top = hierarchy.levels[-1].xyz
        rel = top - top.mean(1, keepdim=True)
        return self.global_mlp(torch.cat([rel, deepest], -1)).amax(1)

    def global_feature(self, hierarchy: Hierarchy, feats: torch.Tensor | None = None) -> torch.Tensor:
        return self._global(hierarchy, self._levels(hierarchy, feats)[-1])

    def point_features(self, hierarchy: Hierarchy, feats: torch.Tensor | None = None
                       ) -> tuple[torch.Tensor, torch.Tensor]:
        """-> per-point (B, N, point_width) and global (B, global_width) features."""
        if not self.segmentation:
            raise RuntimeError("PointNet2Encoder: built without segmentation=True, has no point features")
        outs = self._levels(hierarchy, feats)
        g = self._global(hierarchy, outs[-1])
        xyzs = [hierarchy.xyz] + [lv.xyz for lv in hierarchy.levels]
        x = torch.cat([outs[-1], g.unsqueeze(1).expand(-1, outs[-1].shape[1], -1)], -1)
        for j, fp in enumerate(self.fp):
            fine = len(xyzs) - 2 - j
            x = fp(xyzs[fine], xyzs[fine + 1], outs[fine], x)
        return x, g
