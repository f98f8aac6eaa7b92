"""Bring the services up for a run and take them down after: `launch: auto` starts them as child
processes, `launch: external` finds running ones. Either way the runtime gets one session, a client
and a liveliness monitor, all closed at the end."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import zenoh

from hw.child_process import dies_with_parent, stop_children
from runtime.services.config import SERVICE_NAMES, ServicesConfig
from transport.keys import Keys
from transport.liveliness import ServiceMonitor
from transport.rpc import Client
from transport.zenoh_config import client_config

_PROJECT_ROOT = Path(__file__).resolve().parents[2]


class ServiceStartError(RuntimeError):
    """A service could not be started or reached; the message names it and says what to do."""


@dataclass
class ServiceConnection:
    session: zenoh.Session
    client: Client
    monitor: ServiceMonitor
    keys: Keys
    timeout_s: float
    children: dict[str, subprocess.Popen] = field(default_factory=dict)


def _spawn(service: str, config_path: Path, recording_id: str | None, run_dir: Path) -> subprocess.Popen:
    command = [sys.executable, "-m", "runtime.services.serve", service, str(config_path)]
    if recording_id is not None:
        command += ["--recording-id", recording_id, "--rrd", str(run_dir / f"{service}.rrd")]
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(_PROJECT_ROOT), env.get("PYTHONPATH")]))
    log = open(run_dir / f"{service}.log", "wb")  # noqa: SIM115 - the child owns it from here
    try:
        return subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, env=env, cwd=_PROJECT_ROOT,
                                preexec_fn=dies_with_parent())
    finally:
        log.close()


def _log_tail(run_dir: Path, service: str, lines: int = 15) -> str:
    try:
        return "\n".join((run_dir / f"{service}.log").read_text(errors="replace").splitlines()[-lines:])
    except OSError:
        return "(no log)"


def _wait_started(service: str, child: subprocess.Popen, monitor: ServiceMonitor, timeout: float,
                  endpoint: str, run_dir: Path) -> None:
    deadline = time.monotonic() + timeout
    while monitor.wait_alive(0.05, (service,)):
        if child.poll() is not None:
            raise ServiceStartError(f"{service} service exited with code {child.returncode} while starting "
                                    f"(endpoint {endpoint}); its log ({run_dir / f'{service}.log'}):\n"
                                    f"{_log_tail(run_dir, service)}")
        if time.monotonic() > deadline:
            raise ServiceStartError(f"{service} service started but showed no liveliness token within "
                                    f"{timeout:g} s (services.liveliness.startup_timeout_s); log:\n"
                                    f"{_log_tail(run_dir, service)}")


@contextmanager
def connect_services(config_path: Path, services: ServicesConfig, *, recording_id: str | None = None,
                     run_dir: Path | None = None, names: tuple[str, ...] = SERVICE_NAMES
                     ) -> Iterator[ServiceConnection]:
    """The runtime's connection to the services `names`. `auto`: spawn `runtime serve <name>
    config_path` for each (logs, and .rrd files when `recording_id` is given, under `run_dir`) and
    wait for their tokens; `external`: wait `liveliness.connect_timeout_s` for running ones and fail
    naming the missing ones. Children are stopped and the session closed on exit."""
    if services.launch == "inprocess":
        raise ValueError("services.launch is 'inprocess': the policy runs in the runtime, no services to connect")
    keys = Keys(services.prefix)
    own_dir = run_dir is None  # a folder of our own for the logs: removed when every child exited cleanly
    run_dir = Path(tempfile.mkdtemp(prefix="biassemble-services-")) if own_dir else run_dir
    run_dir.mkdir(parents=True, exist_ok=True)
    children: dict[str, subprocess.Popen] = {}
    with zenoh.open(client_config(services.endpoints(names))) as session:
        monitor = ServiceMonitor(session, keys, names)
        try:
            if services.launch == "auto":
                for name in names:
                    children[name] = _spawn(name, config_path, recording_id, run_dir)
                for name in names:
                    _wait_started(name, children[name], monitor, services.liveliness.startup_timeout_s,
                                  services.endpoint(name), run_dir)
            else:
                missing = monitor.wait_alive(services.liveliness.connect_timeout_s)
                if missing:
                    raise ServiceStartError("services.launch is 'external' but no live " + ", ".join(
                        f"{name} service at {services.endpoint(name)} (token {keys.alive(name)})" for name in missing)
                        + f" within {services.liveliness.connect_timeout_s:g} s; start it with "
                        f"`runtime serve {missing[0]} <robot.yaml>` or set services.launch: auto")
            yield ServiceConnection(session=session, client=Client(session), monitor=monitor, keys=keys,
                                    timeout_s=services.request_timeout_s, children=children)
        finally:
            monitor.close()
            codes = stop_children(children)
            if own_dir and not any(codes.values()):
                shutil.rmtree(run_dir, ignore_errors=True)
