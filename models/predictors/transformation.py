"""The transformation predictor: a cVAE over M, the rigid transform that carries the imaginary
assembled shape S from its own frame to the alignment pose in the world, conditioned on the shape
features, a PointNet++ global feature of the observed scene and the disassembly direction.

M is predicted as (R, t): R from the 6D representation (geodesic loss), t the world position of S's
centroid at alignment (L1), so M = [R | t - R c_S]. The rotation keeps the disassembly predictor's
equivariance: the decoder outputs two vectors in S's frame as weighted sums of equivariant vectors
(the shape vectors, the disassembly direction, their cross products with it); they are the world x
and y axes seen from S, i.e. the first two columns of R^T (y orthonormalised first). The scene
(world frame) enters through invariant PointNet++ features, translation-invariant too: t is
predicted relative to the scene's centroid.

Which way the disassembly direction points along the robot-to-robot line (world y) is a discrete
choice made from the scene (which side part 2 lies on). The geodesic loss has no useful gradient
across such a 180-degree flip, so a side head makes it, trained with BCE, and adds +-d to the
predicted y axis; the geodesic loss refines the rest."""
from __future__ import annotations

from dataclasses import dataclass, field

import torch
import torch.nn.functional as F
from torch import nn

from models.encoders.pointnet2 import Hierarchy, PointNet2Config, PointNet2Encoder, SamplingConfig
from models.geometry import geodesic_angle, rotation_from_6d
from models.predictors.common import GaussianHead, kl_divergence, mlp, reparameterise
from models.predictors.disassembly import ShapeFeatures


def default_scene_encoder() -> PointNet2Config:
    return PointNet2Config(sampling=SamplingConfig(), in_features=2, widths=(64, 128, 128), global_width=128)


@dataclass(frozen=True)
class TransformationConfig:
    scene: PointNet2Config = field(default_factory=default_scene_encoder)
    z_dim: int = 32
    hidden: int = 128
    dir_embed: int = 64
    target_embed: int = 64
    kl_weight: float = 0.02
    rot_weight: float = 10.0
    trans_weight: float = 1.0
    side_weight: float = 1.0
    # the parts' observed centroid offsets enter the condition in this unit: in metres (+-0.18 m on the
    # table) they were too small beside the other features, and the side head stayed near chance
    # (BCE 0.65 after 500 steps)
    offset_scale_m: float = 0.05


@dataclass(frozen=True)
class Transformation:
    R: torch.Tensor  # (B, 3, 3) S frame -> world
    t: torch.Tensor  # (B, 3) world position of S's centroid

    def matrix(self, centroid: torch.Tensor) -> torch.Tensor:
        """(B, 4, 4) M with M @ [x; 1] the aligned world position of a point x of S."""
        M = torch.zeros(self.R.shape[0], 4, 4, dtype=self.R.dtype, device=self.R.device)
        M[:, :3, :3] = self.R
        M[:, :3, 3] = self.t - (self.R @ centroid.unsqueeze(-1)).squeeze(-1)
        M[:, 3, 3] = 1.0
        return M


class TransformationPredictor(nn.Module):
    def __init__(self, shape_channels: int, shape_invariant: int,
                 config: TransformationConfig = TransformationConfig()):
        super().__init__()
        self.config = config
        self.scene = PointNet2Encoder(config.scene)
        self.dir_embed = nn.Linear(shape_channels, config.dir_embed)
        self.target_embed = nn.Linear(3 * shape_channels + 3, config.target_embed)
        cond = shape_invariant + config.scene.global_width + 6 + config.dir_embed
        self.enc = mlp([cond + config.target_embed, config.hidden, config.hidden])
        self.gauss = GaussianHead(config.hidden, config.z_dim)
        self.dec = mlp([cond + config.z_dim, config.hidden, config.hidden, 2 * (2 * shape_channels + 1) + 3])
        self.side = mlp([cond, config.hidden, 1])

    def condition(self, feats: ShapeFeatures, scene: Hierarchy, scene_flags: torch.Tensor,
                  direction: torch.Tensor) -> torch.Tensor:
        """direction (B, 3) in S's frame; scene hierarchy over world points centred on their mean.
        Besides the PointNet++ feature, each part's observed centroid relative to the scene's: where
        the parts lie decides which way the alignment turns them, and max-pooled features learn
        that slowly."""
        proj = (direction.unsqueeze(1) @ feats.equivariant).squeeze(1)
        w = scene_flags / scene_flags.sum(1, keepdim=True).clamp_min(1.0)  # (B, N, 2)
        offsets = (w.transpose(1, 2) @ scene.xyz).flatten(1) / self.config.offset_scale_m  # scene.xyz is centred
        return torch.cat([feats.invariant, self.scene.global_feature(scene, scene_flags), offsets,
                          self.dir_embed(proj)], -1)

    @staticmethod
    def basis(feats: ShapeFeatures, direction: torch.Tensor) -> torch.Tensor:
        """(B, 3, 2 * 4C + 1) equivariant vectors the axes are built from: the shape vectors, the
        disassembly direction and their cross products with it (the direction fixes where the world's
        robot-to-robot axis goes, so it belongs in the span)."""
        d = direction.unsqueeze(-1)
        crosses = torch.cross(d.expand_as(feats.equivariant), feats.equivariant, dim=1)
        return torch.cat([feats.equivariant, crosses, d], -1)

    def side_logit(self, cond: torch.Tensor) -> torch.Tensor:
        """(B,): > 0 when the disassembly direction should end on world +y (part 2 goes to the +y side)."""
        return self.side(cond).squeeze(-1)

    def decode(self, feats: ShapeFeatures, cond: torch.Tensor, z: torch.Tensor,
               scene_centroid: torch.Tensor, direction: torch.Tensor) -> Transformation:
        out = self.dec(torch.cat([cond, z], -1))
        basis = self.basis(feats, direction)
        nb = basis.shape[-1]
        w = out[:, :2 * nb].reshape(-1, 2, nb)
        axes = basis @ w.transpose(1, 2)  # (B, 3, 2): world y, x seen from S
        side = torch.tanh(0.5 * self.side_logit(cond))  # the +-1 choice of which way d points along y
        axes = torch.cat([axes[..., :1] + side[:, None, None] * direction.unsqueeze(-1), axes[..., 1:]], -1)
        # y (the robot-to-robot line the disassembly direction must end on) is orthonormalised first
        yx = rotation_from_6d(torch.cat([axes[..., 0], axes[..., 1]], -1))  # columns y, x, y cross x
        R = torch.stack([yx[..., 1], yx[..., 0], -yx[..., 2]], -1).transpose(1, 2)
        return Transformation(R, scene_centroid + out[:, 2 * nb:])

    def loss(self, feats: ShapeFeatures, cond: torch.Tensor, scene_centroid: torch.Tensor, direction: torch.Tensor,
             R_gt: torch.Tensor, t_gt: torch.Tensor) -> dict[str, torch.Tensor]:
        target = torch.cat([(R_gt @ feats.equivariant).flatten(1), t_gt - scene_centroid], -1)
        mu, logvar = self.gauss(self.enc(torch.cat([cond, self.target_embed(target)], -1)))
        pred = self.decode(feats, cond, reparameterise(mu, logvar), scene_centroid, direction)
        rot = geodesic_angle(pred.R, R_gt).mean()
        trans = (pred.t - t_gt).abs().sum(-1).mean()
        kl = kl_divergence(mu, logvar)
        side_gt = ((R_gt @ direction.unsqueeze(-1))[:, 1, 0] > 0).to(cond.dtype)
        side = F.binary_cross_entropy_with_logits(self.side_logit(cond), side_gt)
        c = self.config
        return {"rot_geodesic": rot, "trans_l1": trans, "trans_kl": kl, "side_bce": side,
                "transformation": c.rot_weight * rot + c.trans_weight * trans + c.kl_weight * kl
                + c.side_weight * side}

    def predict(self, feats: ShapeFeatures, cond: torch.Tensor, scene_centroid: torch.Tensor,
                direction: torch.Tensor, z: torch.Tensor | None = None) -> Transformation:
        if z is None:
            z = torch.zeros(cond.shape[0], self.config.z_dim, dtype=cond.dtype, device=cond.device)
        return self.decode(feats, cond, z, scene_centroid, direction)
