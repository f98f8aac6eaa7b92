import json

import numpy as np
import pytest

from models.checkpoint import CheckpointError
from models.data.episodes import EpisodeStore
from models.data.synthetic import synthetic_cut_box_pairs, synthetic_episode
from models.planner import Policy, PlanningError
from models.policy import LearnedPolicy
from models.presets import tiny_affordance_config, tiny_shape_config
from models.train import TrainConfig
from models.training_jobs import affordance_trainer, shape_trainer
from perception.observation import Observation, PartCloud

CONFIG = TrainConfig(steps=2, batch_size=2, val_every=2, checkpoint_every=2, threads=1)


@pytest.fixture(scope="module")
def checkpoints(tmp_path_factory):
    out = tmp_path_factory.mktemp("ckpt")
    pairs = synthetic_cut_box_pairs(4)
    shape_trainer(pairs, out, CONFIG, tiny_shape_config()).run(progress=False)
    store = EpisodeStore(out / "episodes")
    rng = np.random.default_rng(0)
    for i in range(8):
        store.append(synthetic_episode(rng, pairs, i % 4))
    from models.data.affordance_data import AffordanceDataSettings
    affordance_trainer(store, out, CONFIG, tiny_affordance_config(),
                       AffordanceDataSettings(scene_points=256, target_points=256)).run(progress=False)
    return out


def _observation() -> Observation:
    pairs = synthetic_cut_box_pairs(1, seed=3)
    p, n = pairs.points[0].astype(np.float64), pairs.normals[0].astype(np.float64)
    parts = {"shard_a": PartCloud(p[0][:700] + [0.5, -0.2, 0.05], n[0][:700]),
             "shard_b": PartCloud(p[1][:500] + [0.5, 0.2, 0.05], n[1][:500])}
    return Observation(parts=parts, scene=np.concatenate([c.points for c in parts.values()]), time=0.0,
                       imaginary={"shard_a": p[0], "shard_b": p[1]})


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
    import os
    import socket
    import subprocess
    import sys
    from pathlib import Path

    import yaml
    import zenoh

    from models.service import ServicePolicy
    from runtime.registry import ResolveError, make_policy
    from runtime.services.config import ServicesConfig
    from transport.keys import Keys
    from transport.liveliness import ServiceMonitor
    from transport.rpc import Client
    from transport.zenoh_config import client_config

    obs = _observation()
    local = make_policy("learned", {"checkpoints": str(checkpoints), "threads": 1})
    expected = local.plan(obs, ("left", "right"), np.random.default_rng(5))
    with pytest.raises(ResolveError, match="checkpoint"):
        make_policy("learned", {"checkpoints": str(checkpoints), "checkpoint": 1})

    def port() -> int:
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            return s.getsockname()[1]

    section = {"launch": "external", "prefix": f"learned{os.getpid()}",
               "perception": {"endpoint": f"tcp/127.0.0.1:{port()}"},
               "affordance": {"endpoint": f"tcp/127.0.0.1:{port()}", "policy": "learned",
                              "params": {"checkpoints": str(checkpoints), "threads": 1}}}
    config_path = tmp_path / "robot.yaml"
    config_path.write_text(yaml.safe_dump({"services": section}))
    config = ServicesConfig.model_validate(section)
    root = Path(__file__).resolve().parents[2]
    proc = subprocess.Popen([sys.executable, "-m", "runtime.services.serve", "affordance", str(config_path)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, cwd=root,
                            env=dict(os.environ, PYTHONPATH=str(root)))
    try:
        line = proc.stdout.readline().decode()
        assert "ready" in line, line + proc.stdout.read().decode()[-2000:]
        with zenoh.open(client_config(config.endpoints(("affordance",)))) as session:
            keys = Keys(config.prefix)
            monitor = ServiceMonitor(session, keys, ("affordance",))
            assert monitor.wait_alive(10.0, ("affordance",)) == []
            remote = ServicePolicy(Client(session), keys, timeout_s=30.0)
            got = remote.plan(obs, ("left", "right"), np.random.default_rng(5))
            monitor.close()
    finally:
        proc.terminate()
        proc.wait(10)
        proc.stdout.close()
    assert got.source == "learned"
    assert {a: g.part for a, g in got.grasps.items()} == {a: g.part for a, g in expected.grasps.items()}
    assert np.linalg.norm(got.disassembly_dir) == pytest.approx(1.0)
