"""Named model sizes. `default` is the CPU default (see README for how it relates to the reference);
`tiny` trains in seconds, for tests and smoke runs."""
from __future__ import annotations

from models.encoders.pointnet2 import PointNet2Config, SamplingConfig
from models.encoders.vn_dgcnn import VNDGCNNConfig
from models.predictors.affordance import AffordanceConfig
from models.predictors.disassembly import DisassemblyConfig
from models.predictors.shape_model import ShapeModelConfig
from models.predictors.transformation import TransformationConfig

TINY_SAMPLING = SamplingConfig(npoints=(64, 16), radii=(0.04, 0.1), nsample=16)


def tiny_shape_config() -> ShapeModelConfig:
    return ShapeModelConfig(
        disassembly=DisassemblyConfig(encoder=VNDGCNNConfig(k=8, channels=8, layers=2, out_channels=32),
                                      points_per_part=128, hidden=64),
        transformation=TransformationConfig(scene=PointNet2Config(sampling=TINY_SAMPLING, in_features=2,
                                                                  widths=(32, 64), global_width=64), hidden=64),
        scene_points=256)


def tiny_affordance_config() -> AffordanceConfig:
    pn = PointNet2Config(sampling=TINY_SAMPLING, in_features=2, widths=(32, 64), global_width=64, point_width=64)
    return AffordanceConfig(scene=pn, target=pn, embed=16, hidden=64, z_dim=16, target_samples=20,
                            critic1_points=4, critic1_samples=5)
