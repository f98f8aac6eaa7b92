"""The disassembly and transformation predictors as the one network they are trained as (the paper
trains them end to end; they share the VN-DGCNN shape encoder), with the batch layout both use."""
from __future__ import annotations

from dataclasses import dataclass, field

import torch
from torch import nn

from models.encoders.pointnet2 import Hierarchy, build_hierarchy
from models.predictors.disassembly import DisassemblyConfig, DisassemblyPredictor, ShapeFeatures
from models.predictors.transformation import Transformation, TransformationConfig, TransformationPredictor


@dataclass(frozen=True)
class ShapeModelConfig:
    disassembly: DisassemblyConfig = field(default_factory=DisassemblyConfig)
    transformation: TransformationConfig = field(default_factory=TransformationConfig)
    scene_points: int = 2048


@dataclass(frozen=True)
class ShapeBatch:
    part1: torch.Tensor  # (B, N, 3) imaginary shape, its own frame
    part2: torch.Tensor  # (B, N, 3)
    direction: torch.Tensor  # (B, 3) a feasible disassembly direction, S frame
    scene: torch.Tensor  # (B, M, 3) observed cloud, world frame
    scene_flags: torch.Tensor  # (B, M, 2) one-hot part membership
    R_gt: torch.Tensor  # (B, 3, 3) S frame -> world at alignment
    t_gt: torch.Tensor  # (B, 3) world position of S's centroid at alignment
    Q: torch.Tensor | None = None  # (B, 3, 3) object frame -> S, where the data knows it (evaluation)


@dataclass(frozen=True)
class ShapePrediction:
    direction: torch.Tensor  # (B, 3) S frame, unit
    transformation: Transformation
    M: torch.Tensor  # (B, 4, 4)
    features: ShapeFeatures


class ShapeModel(nn.Module):
    architecture = "biassemble.shape_model"

    def __init__(self, config: ShapeModelConfig = ShapeModelConfig()):
        super().__init__()
        self.config = config
        self.disassembly = DisassemblyPredictor(config.disassembly)
        c2 = self.disassembly.shape.channels
        self.transformation = TransformationPredictor(c2, self.disassembly.shape.invariant_width,
                                                      config.transformation)

    def _scene(self, scene: torch.Tensor):
        centroid = scene.mean(1)
        return build_hierarchy(scene - centroid.unsqueeze(1), self.config.transformation.scene.sampling), centroid

    def loss(self, batch: ShapeBatch) -> dict[str, torch.Tensor]:
        feats = self.disassembly.shape(batch.part1, batch.part2)
        losses = self.disassembly.loss(feats, batch.direction)
        hierarchy, centroid = self._scene(batch.scene)
        cond = self.transformation.condition(feats, hierarchy, batch.scene_flags, batch.direction)
        losses.update(self.transformation.loss(feats, cond, centroid, batch.direction, batch.R_gt, batch.t_gt))
        losses["total"] = losses["disassembly"] + losses["transformation"]
        return losses

    @torch.no_grad()
    def predict(self, part1: torch.Tensor, part2: torch.Tensor, scene: torch.Tensor,
                scene_flags: torch.Tensor, scene_hierarchy: Hierarchy | None = None,
                direction: torch.Tensor | None = None) -> ShapePrediction:
        """`scene_hierarchy`, if given, must be built on `scene` minus its centroid; `direction` (B, 3,
        unit, S's frame), if given, replaces the disassembly predictor's (an ablation)."""
        feats = self.disassembly.shape(part1, part2)
        direction = self.disassembly.predict(feats) if direction is None else direction
        if scene_hierarchy is None:
            hierarchy, centroid = self._scene(scene)
        else:
            hierarchy, centroid = scene_hierarchy, scene.mean(1)
        cond = self.transformation.condition(feats, hierarchy, scene_flags, direction)
        tf = self.transformation.predict(feats, cond, centroid, direction)
        return ShapePrediction(direction, tf, tf.matrix(feats.centroid), feats)
