"""The robot-bridge tests' fixtures: a config on fresh loopback ports under a test-unique prefix, a sim
twin bridge process (`python -m hw.franka.serve`), franky-sim (FR3's FCI over MuJoCo, from its own cached
venv: tests/hw/franka/emulators.py) with one real franky bridge process per arm, and children that are
always reaped."""
from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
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


def franka_config(launch: str = "external", franka: dict[str, Any] | None = None, **sections: Any) -> RobotConfig:
    """Two arms facing each other, no cameras, the franka backend on fresh ports (`franka`: more of
    backend.franka)."""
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
    data["backend"]["franka"].update(franka or {})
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


def _wait_for_line(proc: subprocess.Popen, log: Path, needle: str, timeout_s: float, what: str) -> str:
    """The first line of `log` holding `needle`, once `proc` wrote it; fails with the log's tail."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        text = log.read_text(errors="replace") if log.exists() else ""
        for line in text.splitlines():
            if needle in line:
                return line
        if proc.poll() is not None:
            break
        time.sleep(0.05)
    raise AssertionError(f"{what} did not start (exit {proc.poll()}):\n{text[-3000:]}")


def _stop(proc: subprocess.Popen, grace_s: float = 10.0) -> int:
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
    try:
        return proc.wait(grace_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        return -9


def emulator_venv(name: str) -> Path:
    """The emulator's cached venv (built on first use); a skip only when the package index is unreachable."""
    from tests.hw.franka import emulators

    try:
        return emulators.ensure(name, say=lambda line: print(line, file=sys.stderr, flush=True))
    except emulators.IndexUnreachable as error:
        pytest.skip(str(error))


class FrankySim:
    """franky-sim serving one FR3 per arm of `cfg` (at its q0 and gripper_width0), each on its own loopback
    address; `hosts` arm -> address."""

    def __init__(self, cfg: RobotConfig, folder: Path) -> None:
        venv = emulator_venv("franky-sim")
        self.log = folder / "franky-sim.log"
        first = f"127.77.{os.getpid() % 250 + 1}.1"
        with open(self.log, "wb") as out:
            self.proc = subprocess.Popen(
                [str(venv / "bin" / "python"), str(ROOT / "tests/hw/franka/franky_sim_server.py"),
                 "--arms", str(len(cfg.arms)), "--q0", json.dumps([list(a.q0) for a in cfg.arms]),
                 "--width0", str(cfg.arms[0].gripper_width0), "--first", first],
                stdout=out, stderr=subprocess.STDOUT, cwd=folder)
        line = _wait_for_line(self.proc, self.log, '"hosts"', 120, "franky-sim")
        self.hosts = dict(zip([a.name for a in cfg.arms], json.loads(line)["hosts"]))

    def stop(self) -> int:
        return _stop(self.proc)


class ArmBridges:
    """One real bridge process per arm (`python -m hw.franka.serve SPEC --arm NAME`), as on the robot PCs."""

    def __init__(self, spec: BridgeSpec, folder: Path) -> None:
        self.spec = spec
        path = folder / "spec.json"
        path.write_text(spec.model_dump_json())
        env = dict(os.environ, PYTHONPATH=str(ROOT))
        self.procs: dict[str, subprocess.Popen] = {}
        self.logs: dict[str, Path] = {}
        for arm in spec.arm_names:
            self.logs[arm] = folder / f"bridge-{arm}.log"
            with open(self.logs[arm], "wb") as out:
                self.procs[arm] = subprocess.Popen([sys.executable, "-m", "hw.franka.serve", str(path), "--arm", arm],
                                                   stdout=out, stderr=subprocess.STDOUT, env=env, cwd=ROOT)
        try:
            for arm, proc in self.procs.items():
                _wait_for_line(proc, self.logs[arm], "ready", 60, f"the bridge of arm '{arm}'")
        except BaseException:
            self.stop()
            raise

    def log(self, arm: str) -> str:
        return self.logs[arm].read_text(errors="replace")

    def stop(self) -> dict[str, int]:
        return {arm: _stop(proc) for arm, proc in self.procs.items()}


class FrankyRig:
    """franky-sim + a franky bridge per arm: `spec` is what a runtime connects with."""

    def __init__(self, folder: Path) -> None:
        cfg = franka_config()
        self.sim = FrankySim(cfg, folder)
        self.spec = BridgeSpec.of(franka_config(franka={
            "prefix": cfg.backend.franka.prefix, "endpoints": cfg.backend.franka.endpoints, "hosts": self.sim.hosts,
            "drivers": dict.fromkeys(self.sim.hosts, "franky"), "realtime": "ignore"}))
        try:
            self.bridges = ArmBridges(self.spec, folder)
        except BaseException:
            self.sim.stop()
            raise

    def stop(self) -> tuple[dict[str, int], int]:
        return self.bridges.stop(), self.sim.stop()


@pytest.fixture(scope="module")
def franky(tmp_path_factory) -> Iterator[FrankyRig]:
    rig = FrankyRig(tmp_path_factory.mktemp("franky"))
    try:
        yield rig
    finally:
        bridges, _ = rig.stop()
        assert set(bridges.values()) == {0}, f"a bridge did not shut down cleanly: {bridges}"


@pytest.fixture(scope="module")
def twin(tmp_path_factory) -> Iterator[Twin]:
    twin = Twin(BridgeSpec.of(franka_config()), tmp_path_factory.mktemp("twin"))
    try:
        yield twin
    finally:
        code = twin.stop()
        assert code == 0, "the twin did not shut down cleanly"
