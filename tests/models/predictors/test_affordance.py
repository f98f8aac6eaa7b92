import numpy as np
import torch

from models.data.affordance_data import AffordanceDataSettings, make_affordance_batch
from models.data.synthetic import synthetic_cut_box_pairs, synthetic_episode
from models.geometry import gripper_rotation
from models.predictors.affordance import BiAffordance
from models.presets import tiny_affordance_config

SETTINGS = AffordanceDataSettings(scene_points=256, target_points=256)


def _records(n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    pairs = synthetic_cut_box_pairs(4, seed=seed)
    return [synthetic_episode(rng, pairs, i % 4) for i in range(n)]


def test_biaffordance_overfits_a_tiny_batch():
    torch.manual_seed(0)
    torch.set_num_threads(1)
    recs = _records(40)
    tiny = [r for r in recs if r.success][:2] + [r for r in recs if not r.success][:2]
    assert len(tiny) == 4
    batch = make_affordance_batch(tiny, SETTINGS, np.random.default_rng(0))
    model = BiAffordance(tiny_affordance_config())
    opt = torch.optim.Adam(model.parameters(), 1e-3)
    first = None
    for _ in range(200):
        loss = model.loss(batch)
        first = float(loss["total"].detach()) if first is None else first
        opt.zero_grad()
        loss["total"].backward()
        opt.step()
    with torch.no_grad():
        last = float(np.mean([float(model.loss(batch)["total"]) for _ in range(3)]))
        critic = model.loss(batch)["critic2"]
    assert last < first / 10, (first, last)
    assert float(critic) < 0.6  # the critic learns the outcomes too (BCE of chance is 0.69)


def test_propose_draws_actions_on_the_right_parts():
    torch.manual_seed(0)
    model = BiAffordance(tiny_affordance_config()).eval()
    b = make_affordance_batch(_records(1), SETTINGS, np.random.default_rng(0))
    with torch.no_grad():
        ctx = model.encode(b.scene, b.scene_flags, b.target, b.target_flags, b.direction)
        a1, a2 = model.propose(ctx, b.scene_flags, torch.Generator().manual_seed(0))
    assert b.scene_flags[0, a1.index, 0] == 1 and b.scene_flags[0, a2.index, 1] == 1
    for a in (a1, a2):
        R = gripper_rotation(a.orientation)
        assert (R.T @ R - torch.eye(3)).abs().max() < 1e-5
        assert 0.0 <= a.critic <= 1.0
    # the affordance map is zero off the part and drawn points sit in its top fraction
    part1 = b.scene_flags[0, :, 0] > 0.5
    assert (a1.affordance[~part1] == 0).all()
    assert a1.affordance[a1.index] >= a1.affordance[part1].quantile(0.85)
