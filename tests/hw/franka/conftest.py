"""The robot-bridge tests' fixtures: a config on fresh loopback ports under a test-unique prefix, a sim
twin bridge process (`python -m hw.franka.serve`), and children that are always reaped."""
from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from hw.franka.spec import BridgeSpec
from runtime.config.loader import validate_config
from runtime.config.schema import RobotConfig

ROOT = Path(__file__).resolve().parents[3]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def franka_config(launch: str = "external", **sections: Any) -> RobotConfig:
    """Two arms facing each other, no cameras, the franka backend on fresh ports."""
    data: dict[str, Any] = {
        "arms": [
            {"name": "left", "base": {"xyz": [0.0, -0.6, 0.0], "rpy_deg": [0, 0, 90]}},
            {"name": "right", "base": {"xyz": [0.0, 0.6, 0.0], "rpy_deg": [0, 0, -90]}},
        ],
        "backend": {"kind": "franka", "franka": {
            "launch": launch, "prefix": f"test{os.getpid()}_{free_port()}",
            "endpoints": {"left": f"tcp/127.0.0.1:{free_port()}", "right": f"tcp/127.0.0.1:{free_port()}"}}},
        "scene": {"cameras": []},
        "task": {"initial": "idle", "states": {"idle": {"skill": "move", "params": {"arms": {"left": {"named": "ready"}}}}}},
    }
    data.update(sections)
    return validate_config(data, "tests/hw/franka")


class Twin:
    """A sim twin bridge process serving both arms of `spec`."""

    def __init__(self, spec: BridgeSpec, folder: Path) -> None:
        self.spec = spec
        path = folder / "spec.json"
        path.write_text(spec.model_dump_json())
        env = dict(os.environ, PYTHONPATH=str(ROOT))
        self.proc = subprocess.Popen([sys.executable, "-m", "hw.franka.serve", str(path)], stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, env=env, cwd=ROOT)
        line = self.proc.stdout.readline().decode()
        assert "ready" in line, f"the twin did not start: {line}{self.proc.stdout.read().decode()[-3000:]}"

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(10)

    def stop(self) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        return self.proc.wait(10)


@pytest.fixture(scope="module")
def twin(tmp_path_factory) -> Iterator[Twin]:
    twin = Twin(BridgeSpec.of(franka_config()), tmp_path_factory.mktemp("twin"))
    try:
        yield twin
    finally:
        code = twin.stop()
        assert code == 0, "the twin did not shut down cleanly"
