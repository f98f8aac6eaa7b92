"""Vector-neuron layers (Deng et al., ICCV 2021). A feature is a list of C 3-vectors, stored channel
last: tensors are (..., 3, C), so a channel mix is one matmul on contiguous memory. Every layer
commutes with a rotation applied on the `3` axis (`R @ x`), so a network built from them is
SO(3)-equivariant by construction."""
from __future__ import annotations

import torch
from torch import nn

EPS = 1e-6


class VNLinear(nn.Module):
    """Mixes channels with one weight per (out, in) pair, never across the 3 coordinates."""

    def __init__(self, in_channels: int, out_channels: int):
        super().__init__()
        self.map = nn.Linear(in_channels, out_channels, bias=False)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.map(x)


def vn_leaky_relu(x: torch.Tensor, d: torch.Tensor, negative_slope: float) -> torch.Tensor:
    """Keeps each vector where it points along its direction d, otherwise removes its component along
    d; `negative_slope` blends in the identity (0 gives the plain VN-ReLU)."""
    dot = (x * d).sum(-2, keepdim=True)
    d_sq = (d * d).sum(-2, keepdim=True)
    coef = (dot / (d_sq + EPS)).clamp(max=0.0) * (1.0 - negative_slope)  # (..., 1, C): cheap
    return torch.addcmul(x, coef, d, value=-1.0)


class VNLeakyReLU(nn.Module):
    def __init__(self, channels: int, negative_slope: float = 0.2):
        super().__init__()
        self.direction = VNLinear(channels, channels)
        self.negative_slope = negative_slope

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return vn_leaky_relu(x, self.direction(x), self.negative_slope)


class VNLinearLeakyReLU(nn.Module):
    def __init__(self, in_channels: int, out_channels: int, negative_slope: float = 0.2):
        super().__init__()
        self.linear = VNLinear(in_channels, out_channels)
        self.act = VNLeakyReLU(out_channels, negative_slope)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.act(self.linear(x))


def vn_invariant_gram(x: torch.Tensor) -> torch.Tensor:
    """(B, 3, C) equivariant -> (B, C, C) rotation-invariant Gram matrix, scaled by 1/C."""
    return x.transpose(-1, -2) @ x / x.shape[-1]
