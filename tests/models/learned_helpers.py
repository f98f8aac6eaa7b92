"""What the learned-policy tests share: both checkpoints trained for two steps on synthetic data, a
two-part observation of a synthetic cut box, and the plan a real inference service process returns for it."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from models.data.affordance_data import AffordanceDataSettings
from models.data.episodes import EpisodeStore
from models.data.synthetic import synthetic_cut_box_pairs, synthetic_episode
from models.presets import tiny_affordance_config, tiny_shape_config
from models.train import TrainConfig
from models.training_jobs import affordance_trainer, shape_trainer
from perception.observation import Observation, PartCloud

TINY_TRAINING = TrainConfig(steps=2, batch_size=2, val_every=2, checkpoint_every=2, threads=1)


def train_tiny_checkpoints(out: Path) -> Path:
    """`out` holding a shape model and a BiAffordance of the tiny presets, trained briefly on synthetic
    cut-box pairs and eight synthetic episodes (in `out/episodes`)."""
    pairs = synthetic_cut_box_pairs(4)
    shape_trainer(pairs, out, TINY_TRAINING, tiny_shape_config()).run(progress=False)
    store = EpisodeStore(out / "episodes")
    rng = np.random.default_rng(0)
    for i in range(8):
        store.append(synthetic_episode(rng, pairs, i % 4))
    affordance_trainer(store, out, TINY_TRAINING, tiny_affordance_config(),
                       AffordanceDataSettings(scene_points=256, target_points=256)).run(progress=False)
    return out


def observation() -> Observation:
    pairs = synthetic_cut_box_pairs(1, seed=3)
    p, n = pairs.points[0].astype(np.float64), pairs.normals[0].astype(np.float64)
    parts = {"shard_a": PartCloud(p[0][:700] + [0.5, -0.2, 0.05], n[0][:700]),
             "shard_b": PartCloud(p[1][:500] + [0.5, 0.2, 0.05], n[1][:500])}
    return Observation(parts=parts, scene=np.concatenate([c.points for c in parts.values()]), time=0.0,
                       imaginary={"shard_a": p[0], "shard_b": p[1]})


def plan_behind_the_service(tmp_path, params: dict, obs: Observation, seed: int):
    """The plan a real `runtime serve affordance` process (policy `learned` with `params`) returns over
    Zenoh on loopback."""
    import os
    import socket
    import subprocess
    import sys

    import yaml
    import zenoh

    from models.service import ServicePolicy
    from runtime.services.config import ServicesConfig
    from transport.keys import Keys
    from transport.liveliness import ServiceMonitor
    from transport.rpc import Client
    from transport.zenoh_config import client_config

    def port() -> int:
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            return s.getsockname()[1]

    section = {"launch": "external", "prefix": f"learned{os.getpid()}",
               "perception": {"endpoint": f"tcp/127.0.0.1:{port()}"},
               "affordance": {"endpoint": f"tcp/127.0.0.1:{port()}", "policy": "learned", "params": params}}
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
            got = remote.plan(obs, ("left", "right"), np.random.default_rng(seed))
            monitor.close()
    finally:
        proc.terminate()
        proc.wait(10)
        proc.stdout.close()
    return got
