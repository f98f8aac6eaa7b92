"""Pieces the cVAE predictors share: MLPs, the reparameterisation, the KL term."""
from __future__ import annotations

import torch
from torch import nn


def mlp(widths: list[int], final_activation: nn.Module | None = None) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i, (a, b) in enumerate(zip(widths[:-1], widths[1:])):
        layers.append(nn.Linear(a, b))
        if i < len(widths) - 2:
            layers.append(nn.LeakyReLU(0.1))
    if final_activation is not None:
        layers.append(final_activation)
    return nn.Sequential(*layers)


class GaussianHead(nn.Module):
    """The cVAE encoder's last layer: features -> (mu, logvar)."""

    def __init__(self, in_width: int, z_dim: int):
        super().__init__()
        self.mu = nn.Linear(in_width, z_dim)
        self.logvar = nn.Linear(in_width, z_dim)

    def forward(self, h: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self.mu(h), self.logvar(h).clamp(-10.0, 10.0)


def reparameterise(mu: torch.Tensor, logvar: torch.Tensor) -> torch.Tensor:
    return mu + torch.randn_like(mu) * torch.exp(0.5 * logvar)


def kl_divergence(mu: torch.Tensor, logvar: torch.Tensor) -> torch.Tensor:
    """KL(N(mu, exp(logvar)) || N(0, I)), summed over z, averaged over the batch."""
    return (-0.5 * (1.0 + logvar - mu.pow(2) - logvar.exp()).sum(-1)).mean()
