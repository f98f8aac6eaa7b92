"""VN-DGCNN: a DGCNN whose edge convolutions are vector-neuron layers. Each point's edge feature is
(neighbour - x, x, neighbour x x) over its k nearest neighbours, mean-pooled over the neighbours;
with `dynamic_graph` later layers re-find neighbours in feature space (a rotation-invariant
distance). Input points are centred by the caller, so features are equivariant about that centre.

Speed: the edge convolution's linear map is split by linearity, W [n - x, x, n x x] =
gather(W_a x) + (W_b - W_a) x + W_c (n x x), so only the cross term and the activation run per edge."""
from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from models.layers.vn import VNLeakyReLU, VNLinear, VNLinearLeakyReLU, vn_invariant_gram


@dataclass(frozen=True)
class VNDGCNNConfig:
    # CPU defaults: the reference uses k=20 and 21 channels on 2048 points per part.
    k: int = 12
    channels: int = 16  # vector channels per edge-conv layer
    layers: int = 3
    out_channels: int = 128
    dynamic_graph: bool = False


def knn(x: torch.Tensor, k: int) -> torch.Tensor:
    """x (B, N, D) -> (B, N, k) neighbour indices (the point itself included)."""
    sq = (x * x).sum(-1)
    d = torch.baddbmm(sq.unsqueeze(2) + sq.unsqueeze(1), x, x.transpose(1, 2), alpha=-2.0)
    return d.topk(k, dim=-1, largest=False, sorted=False).indices


def gather_neighbours(x: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
    """x (B, N, 3, C), idx (B, N, k) -> (B, N, k, 3, C)."""
    B, N, _, C = x.shape
    flat_idx = (idx + torch.arange(B, device=x.device).view(B, 1, 1) * N).reshape(-1)
    return x.reshape(B * N, 3, C)[flat_idx].reshape(B, N, idx.shape[-1], 3, C)


def vector_cross(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Cross product on axis -2 of (..., 3, C) tensors, broadcasting; slicing beats linalg.cross on
    this strided layout."""
    a0, a1, a2 = a[..., 0:1, :], a[..., 1:2, :], a[..., 2:3, :]
    b0, b1, b2 = b[..., 0:1, :], b[..., 1:2, :], b[..., 2:3, :]
    return torch.cat([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], dim=-2)


class VNEdgeConv(nn.Module):
    def __init__(self, in_channels: int, out_channels: int, negative_slope: float = 0.2):
        super().__init__()
        self.w_diff = VNLinear(in_channels, out_channels)
        self.w_centre = VNLinear(in_channels, out_channels)
        self.w_cross = VNLinear(in_channels, out_channels)
        self.act = VNLeakyReLU(out_channels, negative_slope)

    def forward(self, x: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
        """x (B, N, 3, C) -> (B, N, 3, out), mean over the k edges."""
        a = self.w_diff(x)
        centre = (self.w_centre(x) - a).unsqueeze(2)
        cross = vector_cross(gather_neighbours(x, idx), x.unsqueeze(2))
        edge = gather_neighbours(a, idx) + centre + self.w_cross(cross)
        return self.act(edge).mean(2)


class VNDGCNN(nn.Module):
    def __init__(self, config: VNDGCNNConfig = VNDGCNNConfig()):
        super().__init__()
        self.config = config
        c = config.channels
        self.edge_convs = nn.ModuleList([VNEdgeConv(1, c)] + [VNEdgeConv(c, c) for _ in range(config.layers - 1)])
        self.fuse = VNLinearLeakyReLU(c * config.layers, config.out_channels)

    def forward(self, points: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """points (B, N, 3) -> equivariant (B, 3, out) and invariant (B, out, out) features. Rotating
        the input (`points @ R.T`) maps the equivariant feature to `R @ feature`."""
        x = points.unsqueeze(-1)  # (B, N, 3, 1)
        idx = knn(points, self.config.k)
        outs = []
        for layer, conv in enumerate(self.edge_convs):
            if layer > 0 and self.config.dynamic_graph:
                idx = knn(x.flatten(2), self.config.k)
            x = conv(x, idx)
            outs.append(x)
        equivariant = self.fuse(torch.cat(outs, dim=-1)).mean(1)
        return equivariant, vn_invariant_gram(equivariant)
