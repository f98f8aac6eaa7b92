"""What the learned-policy tests share: a two-part observation of a synthetic cut box, and the plan a
real inference service process returns for it."""
from __future__ import annotations

import numpy as np

from models.data.synthetic import synthetic_cut_box_pairs
from perception.observation import Observation, PartCloud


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
    from pathlib import Path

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
