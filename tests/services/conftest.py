"""Real service processes on loopback for the service tests: free ports, a robot.yaml with a
`services:` section, and `python -m runtime.services.serve ...` children that are always reaped."""
from __future__ import annotations

import os
import socket
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
import yaml
import zenoh

from runtime.services.config import ServicesConfig
from transport.keys import Keys
from transport.liveliness import ServiceMonitor
from transport.rpc import Client
from transport.zenoh_config import client_config

ROOT = Path(__file__).resolve().parents[2]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def services_yaml(tmp_path: Path) -> Iterator[tuple[Path, ServicesConfig]]:
    """A robot.yaml whose services listen on fresh ports under a test-unique prefix."""
    section = {"launch": "auto", "prefix": f"test{os.getpid()}_{tmp_path.name[-12:].replace('-', '_')}",
               "request_timeout_s": 5.0,
               "perception": {"endpoint": f"tcp/127.0.0.1:{free_port()}"},
               "affordance": {"endpoint": f"tcp/127.0.0.1:{free_port()}"}}
    path = tmp_path / "robot.yaml"
    path.write_text(yaml.safe_dump({"services": section}))
    yield path, ServicesConfig.model_validate(section)


class Children:
    def __init__(self) -> None:
        self.procs: list[subprocess.Popen] = []

    def serve(self, kind: str, config: Path, *extra: str) -> subprocess.Popen:
        """Start a service and return once it says it is ready."""
        env = dict(os.environ, PYTHONPATH=str(ROOT))
        proc = subprocess.Popen([sys.executable, "-m", "runtime.services.serve", kind, str(config), *extra],
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env, cwd=ROOT)
        self.procs.append(proc)
        line = proc.stdout.readline().decode()
        assert "ready" in line, f"{kind} service did not start: {line}{proc.stdout.read().decode()[-2000:]}"
        return proc

    def run(self, kind: str, config: Path) -> subprocess.CompletedProcess:
        """Run a service expected to fail at start; its output, as text."""
        env = dict(os.environ, PYTHONPATH=str(ROOT))
        return subprocess.run([sys.executable, "-m", "runtime.services.serve", kind, str(config)],
                              capture_output=True, text=True, env=env, cwd=ROOT, timeout=30)

    def reap(self) -> None:
        for proc in self.procs:
            if proc.poll() is None:
                proc.kill()
            proc.wait(10)
            proc.stdout.close()


@pytest.fixture
def children() -> Iterator[Children]:
    spawned = Children()
    yield spawned
    spawned.reap()


class ClientSide:
    """The runtime's side of a test: a session dialling both services, a client and a monitor."""

    def __init__(self, session: zenoh.Session, keys: Keys) -> None:
        self.session, self.keys, self.client = session, keys, Client(session)
        self.monitor = ServiceMonitor(session, keys, ("perception", "affordance"))

    def ready(self, *services: str) -> None:
        """Wait until the services' tokens are seen (the session has dialled them)."""
        assert self.monitor.wait_alive(10.0, services) == [], f"{services} never became alive"


@pytest.fixture
def client_session(services_yaml) -> Iterator[ClientSide]:
    _, config = services_yaml
    with zenoh.open(client_config(config.endpoints(("perception", "affordance")))) as session:
        side = ClientSide(session, Keys(config.prefix))
        yield side
        side.monitor.close()


@pytest.fixture
def flat_frame():
    """A synthetic two-part frame perception takes ~0.1 s on: a camera 1 m up looking straight down
    at two patches, each rising 4 cm across its rows, from heights 0.2 m (piece_0) and 0.3 m
    (piece_1)."""
    import numpy as np

    from hw.types import CameraIntrinsics, Frame

    h, w = 480, 640
    looking_down = np.diag([1.0, -1.0, -1.0, 1.0])
    looking_down[2, 3] = 1.0
    depth = np.full((h, w), np.inf, np.float32)
    labels = np.zeros((h, w), np.int32)
    ramp = 0.0002 * np.arange(200, dtype=np.float32)[:, None]
    depth[100:300, 80:280], labels[100:300, 80:280] = 0.8 - ramp, 1
    depth[150:350, 360:560], labels[150:350, 360:560] = 0.7 - ramp, 2
    return Frame(camera="flat", time=2.0, rgb=np.zeros((h, w, 3), np.uint8), depth=depth,
                 intrinsics=CameraIntrinsics(w, h, 600.0, 600.0, w / 2, h / 2), X_WC=looking_down, labels=labels,
                 label_names={1: "piece_0", 2: "piece_1"})
