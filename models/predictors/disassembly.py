"""The disassembly predictor: a cVAE over the direction along which part 2 slides away from part 1,
conditioned on VN-DGCNN features of the imaginary assembled shape.

Per part, VN-DGCNN gives an equivariant feature E_i (3 x C) and an invariant Gram G_i (C x C); as in
the reference, (G_1 + G_2) is applied to each E_i; the shape feature keeps E_1, E_2 beside them
(E G alone is dominated by E's principal direction) -> 4C equivariant vectors, each block scaled to
unit RMS length.
Deliberate deviation from the reference (which flattens them into an MLP): the heads stay exactly
SO(3)-equivariant. The decoder outputs 2C weights from invariant inputs and the direction is the
weighted sum of the equivariant vectors; the encoder sees the direction only through its
projections onto them. Rotating the shape rotates the predicted direction, with no augmentation
needed for it, which is what lets this train in minutes on a CPU."""
from __future__ import annotations

from dataclasses import dataclass, field

import torch
import torch.nn.functional as F
from torch import nn

from models.encoders.vn_dgcnn import VNDGCNN, VNDGCNNConfig
from models.layers.vn import VNLinear
from models.predictors.common import GaussianHead, kl_divergence, mlp, reparameterise


@dataclass(frozen=True)
class DisassemblyConfig:
    encoder: VNDGCNNConfig = field(default_factory=VNDGCNNConfig)
    points_per_part: int = 512
    z_dim: int = 32
    hidden: int = 128
    dir_embed: int = 32
    frame_vectors: int = 3  # equivariant vectors the invariant summary is measured against
    kl_weight: float = 0.02
    dir_weight: float = 5.0


@dataclass(frozen=True)
class ShapeFeatures:
    equivariant: torch.Tensor  # (B, 3, 4C), in the imaginary shape's frame
    invariant: torch.Tensor  # (B, frame_vectors * 4C)
    centroid: torch.Tensor  # (B, 3) of both parts' points, the centre the features are taken about


class ShapeEncoder(nn.Module):
    def __init__(self, config: DisassemblyConfig):
        super().__init__()
        self.vn = VNDGCNN(config.encoder)
        c2 = self.channels = 4 * config.encoder.out_channels
        self.frame = VNLinear(c2, config.frame_vectors)
        self.invariant_width = config.frame_vectors * c2

    def forward(self, part1: torch.Tensor, part2: torch.Tensor) -> ShapeFeatures:
        """part1, part2 (B, N, 3) in the imaginary shape's (any) frame."""
        B = part1.shape[0]
        both = torch.cat([part1, part2], 1)
        centroid = both.mean(1)
        # scale-normalised (by the RMS radius): VN layers are homogeneous, so metres would shrink
        # every feature by powers of the object's size
        scale = (both - centroid.unsqueeze(1)).pow(2).sum(-1).mean(1).sqrt().clamp_min(1e-6)
        pts = (torch.cat([part1, part2], 0) - torch.cat([centroid, centroid], 0).unsqueeze(1)) \
            / torch.cat([scale, scale], 0)[:, None, None]
        equiv, gram = self.vn(pts)  # (2B, 3, C), (2B, C, C)
        g = gram[:B] + gram[B:]
        g = g / (g.diagonal(dim1=1, dim2=2).mean(-1)[:, None, None] + 1e-6)
        blocks = [equiv[:B], equiv[B:], equiv[:B] @ g, equiv[B:] @ g]
        e = torch.cat([b / (b.pow(2).sum(1).mean(-1).sqrt()[:, None, None] + 1e-6) for b in blocks], dim=-1)
        invariant = (self.frame(e).transpose(1, 2) @ e).flatten(1)  # (B, frame_vectors * 4C)
        return ShapeFeatures(e, invariant, centroid)


class DisassemblyPredictor(nn.Module):
    def __init__(self, config: DisassemblyConfig = DisassemblyConfig()):
        super().__init__()
        self.config = config
        self.shape = ShapeEncoder(config)
        c2 = self.shape.channels
        inv = self.shape.invariant_width
        self.dir_embed = nn.Linear(c2, config.dir_embed)
        self.enc = mlp([inv + config.dir_embed, config.hidden, config.hidden])
        self.gauss = GaussianHead(config.hidden, config.z_dim)
        self.dec = mlp([inv + config.z_dim, config.hidden, config.hidden, c2])

    def decode(self, feats: ShapeFeatures, z: torch.Tensor) -> torch.Tensor:
        w = self.dec(torch.cat([feats.invariant, z], -1))  # (B, 2C)
        return (feats.equivariant @ w.unsqueeze(-1)).squeeze(-1)  # (B, 3), not normalised

    def forward(self, feats: ShapeFeatures, direction: torch.Tensor
                ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        proj = (direction.unsqueeze(1) @ feats.equivariant).squeeze(1)  # (B, 2C) invariant
        mu, logvar = self.gauss(self.enc(torch.cat([feats.invariant, self.dir_embed(proj)], -1)))
        return self.decode(feats, reparameterise(mu, logvar)), mu, logvar

    def loss(self, feats: ShapeFeatures, direction: torch.Tensor) -> dict[str, torch.Tensor]:
        pred, mu, logvar = self(feats, direction)
        cos = 1.0 - F.cosine_similarity(pred, direction, dim=-1).mean()
        kl = kl_divergence(mu, logvar)
        return {"dir_cos": cos, "dir_kl": kl,
                "disassembly": self.config.dir_weight * cos + self.config.kl_weight * kl}

    def predict(self, feats: ShapeFeatures, z: torch.Tensor | None = None) -> torch.Tensor:
        """Unit directions (B, 3); z = 0 (the reference's inference) unless given."""
        if z is None:
            z = torch.zeros(feats.invariant.shape[0], self.config.z_dim, dtype=feats.invariant.dtype,
                            device=feats.invariant.device)
        return F.normalize(self.decode(feats, z), dim=-1)
