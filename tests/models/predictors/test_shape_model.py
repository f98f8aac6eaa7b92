"""Each predictor overfits a tiny batch: the disassembly predictor, the transformation predictor, and
both as the shape model trains them."""
import numpy as np
import torch

from models.data.pairs import SceneSettings, make_shape_batch
from models.data.synthetic import synthetic_cut_box_pairs
from models.predictors.shape_model import ShapeModel
from models.presets import tiny_shape_config


def _overfit(loss_key: str, steps: int = 200) -> tuple[float, float]:
    torch.manual_seed(0)
    torch.set_num_threads(1)
    model = ShapeModel(tiny_shape_config())
    batch = make_shape_batch(synthetic_cut_box_pairs(2), np.array([0, 1]),
                             SceneSettings(points_per_part=128, scene_points=256), torch.Generator().manual_seed(0))
    opt = torch.optim.Adam(model.parameters(), 1e-3)
    first = None
    for _ in range(steps):
        loss = model.loss(batch)[loss_key]
        first = float(loss.detach()) if first is None else first
        opt.zero_grad()
        loss.backward()
        opt.step()
    torch.manual_seed(1)
    with torch.no_grad():
        last = float(np.mean([float(model.loss(batch)[loss_key]) for _ in range(3)]))
    return first, last


def test_shape_model_overfits_a_tiny_batch():
    first, last = _overfit("total", steps=300)
    assert last < first / 10, (first, last)


def test_disassembly_predictor_overfits_a_tiny_batch():
    first, last = _overfit("disassembly", steps=150)
    assert last < first / 10, (first, last)


def test_transformation_prediction_is_a_rigid_transform():
    torch.manual_seed(0)
    model = ShapeModel(tiny_shape_config())
    b = make_shape_batch(synthetic_cut_box_pairs(3), np.arange(3), SceneSettings(points_per_part=128, scene_points=256),
                         torch.Generator().manual_seed(0))
    pred = model.predict(b.part1, b.part2, b.scene, b.scene_flags)
    R = pred.M[:, :3, :3]
    assert (R.transpose(1, 2) @ R - torch.eye(3)).abs().max() < 1e-5
    assert (torch.linalg.det(R) - 1).abs().max() < 1e-5
    assert torch.allclose(pred.direction.norm(dim=-1), torch.ones(3), atol=1e-5)
    # M carries S's centroid to the predicted alignment position
    c = torch.cat([b.part1, b.part2], 1).mean(1)
    moved = (R @ c.unsqueeze(-1)).squeeze(-1) + pred.M[:, :3, 3]
    assert (moved - pred.transformation.t).abs().max() < 1e-5


def test_predicted_direction_rotates_with_the_shape():
    torch.manual_seed(0)
    model = ShapeModel(tiny_shape_config()).eval()
    b = make_shape_batch(synthetic_cut_box_pairs(1), np.arange(1), SceneSettings(points_per_part=128, scene_points=256),
                         torch.Generator().manual_seed(0))
    from models.geometry import random_rotations
    Rq = random_rotations(1, torch.Generator().manual_seed(5))[0]
    d0 = model.predict(b.part1, b.part2, b.scene, b.scene_flags).direction
    d1 = model.predict(b.part1 @ Rq.T, b.part2 @ Rq.T, b.scene, b.scene_flags).direction
    assert (d1 - d0 @ Rq.T).abs().max() < 1e-4
