import json

import numpy as np
import pytest

from models.checkpoint import CheckpointError
from models.planner import Policy, PlanningError
from models.policy import LearnedPolicy
from perception.observation import Observation
from tests.models.learned_helpers import observation as _observation
from tests.models.learned_helpers import plan_behind_the_service, train_tiny_checkpoints

@pytest.fixture(scope="module")
def checkpoints(tmp_path_factory):
    return train_tiny_checkpoints(tmp_path_factory.mktemp("ckpt"))


def test_plan_is_a_valid_assembly_plan(checkpoints):
    policy = LearnedPolicy.from_checkpoints(checkpoints, threads=1)
    assert isinstance(policy, Policy)
    obs = _observation()
    plan = policy.plan(obs, ("left", "right"), np.random.default_rng(0))
    assert plan.source == "learned"
    assert {g.part for g in plan.grasps.values()} == {"shard_a", "shard_b"}
    assert plan.grasps["left"].part == "shard_a"
    for arm, grasp in plan.grasps.items():
        R = grasp.X_WG[:3, :3]
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-5)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-5)
        cloud = obs.parts[grasp.part].points
        assert np.min(np.linalg.norm(cloud - grasp.contact_point, axis=1)) < 1e-6  # on its own part
        np.testing.assert_allclose(grasp.X_WG[:3, 3], grasp.contact_point)
    assert np.linalg.norm(plan.disassembly_dir) == pytest.approx(1.0, abs=1e-5)
    M = plan.alignment
    np.testing.assert_allclose(M[:3, :3].T @ M[:3, :3], np.eye(3), atol=1e-5)
    np.testing.assert_allclose(M[3], [0, 0, 0, 1])
    for name, part in obs.parts.items():
        scores = plan.affordance[name]
        assert scores.shape == (len(part.points),) and scores.min() >= 0 and scores.max() <= 1
    for arm, ranked in plan.candidates.items():  # the network's choice first, then its critic's next best
        assert ranked[0] is plan.grasps[arm] and 1 < len(ranked) <= 12
        assert all(g.part == plan.grasps[arm].part for g in ranked)
        rest = [g.score for g in ranked[1:]]
        assert rest == sorted(rest, reverse=True)
    again = policy.plan(obs, ("left", "right"), np.random.default_rng(0))
    np.testing.assert_array_equal(again.grasps["right"].X_WG, plan.grasps["right"].X_WG)


def test_bad_observations_are_planning_errors(checkpoints):
    policy = LearnedPolicy.from_checkpoints(checkpoints)
    obs = _observation()
    with pytest.raises(PlanningError, match="imaginary shape for part"):
        policy.plan(Observation(obs.parts, obs.scene, 0.0, {"shard_a": obs.imaginary["shard_a"]}),
                    ("l", "r"), np.random.default_rng(0))
    with pytest.raises(PlanningError, match="exactly 2"):
        policy.plan(Observation({"shard_a": obs.parts["shard_a"]}, obs.scene, 0.0, obs.imaginary),
                    ("l", "r"), np.random.default_rng(0))


def test_wrong_architecture_or_version_is_a_clear_error(checkpoints, tmp_path):
    import shutil

    for name in ("shape_model", "affordance"):
        for ext in ("json", "pt"):
            shutil.copy(checkpoints / f"{name}.{ext}", tmp_path / f"{name}.{ext}")
    manifest_path = tmp_path / "affordance.json"
    good = json.loads(manifest_path.read_text())
    manifest_path.write_text(json.dumps({**good, "architecture": "biassemble.shape_model"}))
    with pytest.raises(CheckpointError, match="architecture 'biassemble.shape_model', expected 'biassemble.biaffordance'"):
        LearnedPolicy.from_checkpoints(tmp_path)
    manifest_path.write_text(json.dumps({**good, "format_version": 7}))
    with pytest.raises(CheckpointError, match="format_version 7, expected 1"):
        LearnedPolicy.from_checkpoints(tmp_path)
    wider = json.loads(json.dumps(good))
    wider["config"]["hidden"] = 96  # a config the stored weights do not fit
    manifest_path.write_text(json.dumps(wider))
    with pytest.raises(CheckpointError, match="architecture mismatch at .*checkpoint has .* the model expects"):
        LearnedPolicy.from_checkpoints(tmp_path)
    wider["config"]["no_such_field"] = 1
    manifest_path.write_text(json.dumps(wider))
    with pytest.raises(ValueError, match="unknown key"):
        LearnedPolicy.from_checkpoints(tmp_path)
    (tmp_path / "shape_model.json").unlink()
    with pytest.raises(CheckpointError, match="no checkpoint manifest"):
        LearnedPolicy.from_checkpoints(tmp_path)


def test_learned_policy_by_name_in_process_and_behind_the_inference_service(checkpoints, tmp_path):
    """`policy: learned` with `params.checkpoints` loads the same plans in-process and from a real
    `runtime serve affordance` process over Zenoh on loopback."""
    from runtime.registry import ResolveError, make_policy

    obs = _observation()
    local = make_policy("learned", {"checkpoints": str(checkpoints), "threads": 1})
    expected = local.plan(obs, ("left", "right"), np.random.default_rng(5))
    with pytest.raises(ResolveError, match="checkpoint"):
        make_policy("learned", {"checkpoints": str(checkpoints), "checkpoint": 1})
    got = plan_behind_the_service(tmp_path, {"checkpoints": str(checkpoints), "threads": 1}, obs, 5)
    assert got.source == "learned"
    assert {a: g.part for a, g in got.grasps.items()} == {a: g.part for a, g in expected.grasps.items()}
    assert np.linalg.norm(got.disassembly_dir) == pytest.approx(1.0)


def test_the_papers_ablations_change_what_they_name(checkpoints):
    from models.policy import Ablation, imperfect

    obs = _observation()
    arms = ("left", "right")
    full = LearnedPolicy.from_checkpoints(checkpoints, threads=1).plan(obs, arms, np.random.default_rng(2))
    centroids = LearnedPolicy.from_checkpoints(checkpoints, threads=1, ablation=Ablation(disassembly="centroids"))
    plan = centroids.plan(obs, arms, np.random.default_rng(2))
    d_S = plan.alignment[:3, :3].T @ plan.disassembly_dir  # back in the imaginary shape's frame
    between = obs.imaginary["shard_b"].mean(0) - obs.imaginary["shard_a"].mean(0)
    assert np.degrees(np.arccos(d_S @ between / np.linalg.norm(between))) < 5.0
    random_points = LearnedPolicy.from_checkpoints(checkpoints, threads=1, ablation=Ablation(affordance=False))
    plan = random_points.plan(obs, arms, np.random.default_rng(2))
    assert {a: g.part for a, g in plan.grasps.items()} == {a: g.part for a, g in full.grasps.items()}
    assert any(not np.allclose(plan.grasps[a].contact_point, full.grasps[a].contact_point) for a in arms)
    noisy = Ablation(shape_noise_m=0.004, shape_missing=0.2)
    plan = LearnedPolicy.from_checkpoints(checkpoints, threads=1, ablation=noisy).plan(obs, arms,
                                                                                      np.random.default_rng(2))
    assert not np.allclose(plan.alignment, full.alignment)
    points = obs.imaginary["shard_a"]
    cut = imperfect(points, Ablation(shape_missing=0.2), np.random.default_rng(0))
    assert len(cut) == len(points) - int(0.2 * len(points))
    gone = points[~(np.linalg.norm(points[:, None] - cut[None], axis=-1).min(1) < 1e-12)]
    reach = np.linalg.norm(gone - gone.mean(0), axis=1).max()  # one region around a point, not scattered
    assert reach < np.linalg.norm(points - points.mean(0), axis=1).max()
