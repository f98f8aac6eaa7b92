"""The BiAffordance predictor (paper section 4.3 and appendix C): modules M1 and M2, each an
affordance MLP (where to grasp), an actor cVAE (the gripper orientation at that point: approach axis
+ x axis, 6D, geodesic + KL) and a critic MLP (how likely the action succeeds). M2 is conditioned on
the first gripper's action.

Inputs: a PointNet++ segmentation backbone on the observed scene (xyz + part flag: per-point
features), a second PointNet++ on the target S' = M S (both parts at the alignment pose, xyz + part
flag: a global feature, plus its offset from the scene), and the disassembly direction at the
alignment pose v'. All coordinates are taken relative to the scene's centroid.

Training targets, as in the reference (all heads in one loop):
- critic2: BCE on the episode's outcome.
- affordance2 at the recorded p2: mean of the top-k critic2 scores over n actor2 samples.
- critic1: over affordance2's top points on part 2 x actor2 samples, the mean of the top-k critic2
  scores; 0 where the episode failed at the first grasp (the record says g1 itself was bad).
- affordance1 at the recorded p1: mean of the top-k critic1 scores over n actor1 samples.
- actors: geodesic + KL on successful episodes only.
Total = actor1 + actor2 + aux_weight x (the four others)."""
from __future__ import annotations

from dataclasses import dataclass, field

import torch
import torch.nn.functional as F
from torch import nn

from models.encoders.pointnet2 import (Hierarchy, PointNet2Config, PointNet2Encoder, SamplingConfig,
                                       build_hierarchy, slice_hierarchy)
from models.geometry import geodesic_angle, gripper_orientation_6d, gripper_rotation
from models.predictors.common import GaussianHead, kl_divergence, mlp, reparameterise


def default_scene_backbone() -> PointNet2Config:
    return PointNet2Config(sampling=SamplingConfig(), in_features=2, widths=(64, 128, 128),
                           global_width=128, point_width=128)


def default_target_encoder() -> PointNet2Config:
    return PointNet2Config(sampling=SamplingConfig(), in_features=2, widths=(64, 128, 128), global_width=128)


@dataclass(frozen=True)
class AffordanceConfig:
    scene: PointNet2Config = field(default_factory=default_scene_backbone)
    target: PointNet2Config = field(default_factory=default_target_encoder)
    embed: int = 32
    hidden: int = 128
    z_dim: int = 32
    kl_weight: float = 0.02
    aux_weight: float = 0.01
    # training targets
    target_samples: int = 100
    target_topk: int = 10
    critic1_points: int = 10
    critic1_samples: int = 10
    # inference sampling (the reference's counts)
    infer_points: int = 10
    infer_samples: int = 10
    top_fraction: float = 0.1


@dataclass(frozen=True)
class AffordanceBatch:
    scene: torch.Tensor  # (B, N, 3) observed cloud, world
    scene_flags: torch.Tensor  # (B, N, 2) one-hot: part 1, part 2
    target: torch.Tensor  # (B, Nt, 3) S' (both parts at the alignment pose), world
    target_flags: torch.Tensor  # (B, Nt, 2)
    direction: torch.Tensor  # (B, 3) v', world
    p1: torch.Tensor  # (B,) index into scene of gripper 1's contact point
    p2: torch.Tensor  # (B,)
    r1: torch.Tensor  # (B, 6) gripper 1: approach axis, x axis (world)
    r2: torch.Tensor  # (B, 6)
    success: torch.Tensor  # (B,) float 0/1
    first_grasp_failed: torch.Tensor  # (B,) bool


@dataclass(frozen=True)
class Context:
    points: torch.Tensor  # (B, N, F) per-point backbone features
    coords: torch.Tensor  # (B, N, 3) scene coordinates relative to the centroid
    shared: torch.Tensor  # (B, G) target feature + target offset + direction embedding


class ActorCVAE(nn.Module):
    def __init__(self, cond: int, config: AffordanceConfig):
        super().__init__()
        self.z_dim = config.z_dim
        self.kl_weight = config.kl_weight
        self.embed = nn.Linear(6, config.embed)
        self.enc = mlp([cond + config.embed, config.hidden, config.hidden])
        self.gauss = GaussianHead(config.hidden, config.z_dim)
        self.dec = mlp([cond + config.z_dim, config.hidden, config.hidden, 6])

    def decode(self, cond: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
        """-> (B, 6) orthonormalised (approach, x axis)."""
        return gripper_orientation_6d(gripper_rotation(self.dec(torch.cat([cond, z], -1))))

    def sample(self, cond: torch.Tensor, generator: torch.Generator | None = None) -> torch.Tensor:
        z = torch.randn(cond.shape[0], self.z_dim, generator=generator, dtype=cond.dtype,
                        device=generator.device if generator is not None else cond.device)
        return self.decode(cond, z.to(cond.device))

    def loss(self, cond: torch.Tensor, r: torch.Tensor) -> torch.Tensor:
        mu, logvar = self.gauss(self.enc(torch.cat([cond, self.embed(r)], -1)))
        pred = self.dec(torch.cat([cond, reparameterise(mu, logvar)], -1))
        return geodesic_angle(gripper_rotation(pred), gripper_rotation(r)).mean() + self.kl_weight * kl_divergence(mu, logvar)


@dataclass(frozen=True)
class GripperAction:
    index: torch.Tensor  # () index into the scene cloud
    orientation: torch.Tensor  # (6,)
    critic: float
    affordance: torch.Tensor  # (N,) the map it was drawn from (0 outside the part)


class BiAffordance(nn.Module):
    architecture = "biassemble.biaffordance"

    def __init__(self, config: AffordanceConfig = AffordanceConfig()):
        super().__init__()
        self.config = config
        c = config
        self.scene_backbone = PointNet2Encoder(c.scene, segmentation=True)
        self.target_encoder = PointNet2Encoder(c.target)
        self.dir_embed = nn.Linear(3, c.embed)
        self.point_embed = nn.Linear(3, c.embed)
        self.orient_embed = nn.Linear(6, c.embed)
        shared = c.target.global_width + 3 + c.embed
        cond1 = c.scene.point_width + c.embed + shared
        g1 = c.scene.point_width + 2 * c.embed
        cond2 = cond1 + g1
        sig = nn.Sigmoid
        self.affordance1 = mlp([cond1, c.hidden, c.hidden, 1], sig())
        self.affordance2 = mlp([cond2, c.hidden, c.hidden, 1], sig())
        self.critic1 = mlp([cond1 + c.embed, c.hidden, c.hidden, 1], sig())
        self.critic2 = mlp([cond2 + c.embed, c.hidden, c.hidden, 1], sig())
        self.actor1 = ActorCVAE(cond1, c)
        self.actor2 = ActorCVAE(cond2, c)

    # ---- features -------------------------------------------------------------------------------
    def encode(self, scene: torch.Tensor, scene_flags: torch.Tensor, target: torch.Tensor,
               target_flags: torch.Tensor, direction: torch.Tensor,
               scene_hierarchy: Hierarchy | None = None, target_hierarchy: Hierarchy | None = None) -> Context:
        """Hierarchies, if given, must be built on the clouds centred on the scene's centroid."""
        centroid = scene.mean(1, keepdim=True)
        coords = scene - centroid
        c = self.config
        if scene_hierarchy is None and target_hierarchy is None and c.scene.sampling == c.target.sampling \
                and scene.shape == target.shape:  # one batched FPS loop for both clouds
            B = scene.shape[0]
            both = build_hierarchy(torch.cat([coords, target - centroid]), c.scene.sampling)
            scene_hierarchy, target_hierarchy = slice_hierarchy(both, 0, B), slice_hierarchy(both, B, 2 * B)
        if scene_hierarchy is None:
            scene_hierarchy = build_hierarchy(coords, c.scene.sampling)
        if target_hierarchy is None:
            target_hierarchy = build_hierarchy(target - centroid, c.target.sampling)
        points, _ = self.scene_backbone.point_features(scene_hierarchy, scene_flags)
        g = self.target_encoder.global_feature(target_hierarchy, target_flags)
        offset = target.mean(1) - centroid.squeeze(1)
        return Context(points, coords, torch.cat([g, offset, self.dir_embed(direction)], -1))

    @staticmethod
    def _take(x: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
        """x (B, N, F), idx (B,) or (B, K) -> (B, F) or (B, K, F)."""
        flat = idx.reshape(idx.shape[0], -1)
        out = torch.gather(x, 1, flat.unsqueeze(-1).expand(-1, -1, x.shape[-1]))
        return out.reshape(*idx.shape, x.shape[-1])

    def cond1(self, ctx: Context, idx: torch.Tensor) -> torch.Tensor:
        """Per contact point (idx (B,) or (B, K)): (f_p, f_point, f_S', f_v')."""
        fp = self._take(ctx.points, idx)
        shared = ctx.shared if idx.dim() == 1 else ctx.shared.unsqueeze(1).expand(*idx.shape, -1)
        return torch.cat([fp, self.point_embed(self._take(ctx.coords, idx)), shared], -1)

    def g1_feature(self, ctx: Context, p1: torch.Tensor, r1: torch.Tensor) -> torch.Tensor:
        """(B,) index, (B, 6) -> (B, G1): the first action's feature M2 is conditioned on."""
        return torch.cat([self._take(ctx.points, p1), self.point_embed(self._take(ctx.coords, p1)),
                          self.orient_embed(r1)], -1)

    def cond2(self, ctx: Context, idx: torch.Tensor, g1: torch.Tensor) -> torch.Tensor:
        c1 = self.cond1(ctx, idx)
        g = g1 if idx.dim() == 1 else g1.unsqueeze(1).expand(*idx.shape, -1)
        return torch.cat([c1, g], -1)

    def critic(self, which: int, cond: torch.Tensor, r: torch.Tensor) -> torch.Tensor:
        head = self.critic1 if which == 1 else self.critic2
        return head(torch.cat([cond, self.orient_embed(r)], -1)).squeeze(-1)

    def _sampled_score(self, which: int, cond: torch.Tensor, n: int, k: int) -> torch.Tensor:
        """cond (..., W) -> (...,): mean of the top-k critic scores over n actor samples."""
        actor = self.actor1 if which == 1 else self.actor2
        rep = cond.unsqueeze(-2).expand(*cond.shape[:-1], n, cond.shape[-1])
        scores = self.critic(which, rep, actor.sample(rep.reshape(-1, cond.shape[-1])).reshape(*rep.shape[:-1], 6))
        return scores.topk(min(k, n), dim=-1).values.mean(-1)

    # ---- training -------------------------------------------------------------------------------
    def loss(self, batch: AffordanceBatch) -> dict[str, torch.Tensor]:
        c = self.config
        ctx = self.encode(batch.scene, batch.scene_flags, batch.target, batch.target_flags, batch.direction)
        c1 = self.cond1(ctx, batch.p1)
        g1 = self.g1_feature(ctx, batch.p1, batch.r1)
        c2 = self.cond2(ctx, batch.p2, g1)
        ok = batch.success > 0.5
        zero = c1.sum() * 0.0
        actor1 = self.actor1.loss(c1[ok], batch.r1[ok]) if ok.any() else zero
        actor2 = self.actor2.loss(c2[ok], batch.r2[ok]) if ok.any() else zero
        critic2 = F.binary_cross_entropy(self.critic(2, c2, batch.r2), batch.success)
        with torch.no_grad():
            c1d, c2d, g1d = c1.detach(), c2.detach(), g1.detach()
            aff2_target = self._sampled_score(2, c2d, c.target_samples, c.target_topk)
            # critic1: affordance2's best points on part 2, each scored by actor2 samples + critic2
            n_pts = ctx.points.shape[1]
            all_idx = torch.arange(n_pts, device=c1.device).expand(c1.shape[0], n_pts)
            aff2_map = self.affordance2(self.cond2(ctx, all_idx, g1d)).squeeze(-1)
            aff2_map = torch.where(batch.scene_flags[..., 1] > 0.5, aff2_map, torch.full_like(aff2_map, -1.0))
            best = aff2_map.topk(min(c.critic1_points, n_pts), dim=-1).indices  # (B, P)
            c2_best = self.cond2(ctx, best, g1d)  # (B, P, W)
            rep = c2_best.unsqueeze(-2).expand(*c2_best.shape[:-1], c.critic1_samples, c2_best.shape[-1])
            r_s = self.actor2.sample(rep.reshape(-1, rep.shape[-1])).reshape(*rep.shape[:-1], 6)
            s = self.critic(2, rep, r_s).flatten(1)  # (B, P * S)
            critic1_target = s.topk(min(c.target_topk, s.shape[1]), dim=-1).values.mean(-1)
            critic1_target = torch.where(batch.first_grasp_failed, torch.zeros_like(critic1_target), critic1_target)
        critic1 = (self.critic(1, c1, batch.r1) - critic1_target).abs().mean()
        with torch.no_grad():
            aff1_target = self._sampled_score(1, c1d, c.target_samples, c.target_topk)
        aff1 = (self.affordance1(c1).squeeze(-1) - aff1_target).abs().mean()
        aff2 = (self.affordance2(c2).squeeze(-1) - aff2_target).abs().mean()
        total = actor1 + actor2 + c.aux_weight * (critic2 + aff2 + critic1 + aff1)
        return {"actor1": actor1, "actor2": actor2, "critic1": critic1, "critic2": critic2,
                "affordance1": aff1, "affordance2": aff2, "total": total}

    # ---- inference ------------------------------------------------------------------------------
    def _sample_actions(self, which: int, ctx: Context, part_mask: torch.Tensor, g1: torch.Tensor | None,
                        generator: torch.Generator, count: int = 1, random_points: bool = False
                        ) -> list[GripperAction]:
        """Batch of one. Draw points from the top fraction of the affordance map (`random_points`: from
        the whole part, the paper's "w/o affordance"), actor samples at each, and one action from the
        top fraction of their critic scores (the reference's choice); then, up to `count` in all, the
        other best actions by critic score."""
        c = self.config
        candidates = torch.nonzero(part_mask[0]).squeeze(-1)
        if candidates.numel() == 0:
            raise ValueError(f"BiAffordance: part {which} has no points in the scene cloud")
        cond_fn = (lambda idx: self.cond1(ctx, idx)) if which == 1 else (lambda idx: self.cond2(ctx, idx, g1))
        aff_head = self.affordance1 if which == 1 else self.affordance2
        actor = self.actor1 if which == 1 else self.actor2
        scores = aff_head(cond_fn(candidates.unsqueeze(0))).squeeze(-1)[0]  # (P,)
        if random_points:
            top = torch.arange(candidates.numel(), device=scores.device)
        else:
            top = scores.topk(max(1, int(round(c.top_fraction * candidates.numel())))).indices
        n_top = top.numel()
        pick = top[torch.randperm(n_top, generator=generator, device=generator.device)[:c.infer_points].to(top.device)]
        points = candidates[pick]  # (p,)
        cond = cond_fn(points.unsqueeze(0))[0]  # (p, W)
        cond = cond.repeat_interleave(c.infer_samples, 0)  # (p * s, W)
        z = torch.randn(cond.shape[0], c.z_dim, generator=generator, dtype=cond.dtype, device=generator.device)
        r = actor.decode(cond, z.to(cond.device))
        critic = self.critic(which, cond, r)
        n_best = max(1, int(round(c.top_fraction * critic.numel())))
        best = critic.topk(max(n_best, min(count, critic.numel()))).indices  # by score, descending
        choice = int(best[torch.randint(n_best, (1,), generator=generator, device=generator.device)])
        order = [choice] + [int(i) for i in best if int(i) != choice][:max(0, count - 1)]
        full = torch.zeros(part_mask.shape[1], dtype=scores.dtype, device=scores.device)
        full[candidates] = scores
        index = points.repeat_interleave(c.infer_samples)
        return [GripperAction(index[i], r[i], float(critic[i]), full) for i in order]

    @torch.no_grad()
    def propose(self, ctx: Context, scene_flags: torch.Tensor, generator: torch.Generator
                ) -> tuple[GripperAction, GripperAction]:
        """The first gripper's action on part 1, then the second's on part 2 conditioned on it."""
        first, second = self.propose_ranked(ctx, scene_flags, generator, 1)
        return first[0], second[0]

    @torch.no_grad()
    def propose_ranked(self, ctx: Context, scene_flags: torch.Tensor, generator: torch.Generator, count: int,
                       random_points: bool = False) -> tuple[list[GripperAction], list[GripperAction]]:
        """Up to `count` actions per gripper, `propose`'s first and then the critic's next best (the
        second gripper's all conditioned on the first gripper's first action): for a runtime that
        checks reach and clearance before it executes a grasp."""
        a1 = self._sample_actions(1, ctx, scene_flags[..., 0] > 0.5, None, generator, count, random_points)
        g1 = self.g1_feature(ctx, a1[0].index.view(1), a1[0].orientation.unsqueeze(0))
        a2 = self._sample_actions(2, ctx, scene_flags[..., 1] > 0.5, g1, generator, count, random_points)
        return a1, a2
