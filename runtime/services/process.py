"""One service process (`runtime serve perception|affordance robot.yaml`): it listens on its endpoint,
holds its liveliness token while its worker can answer, serves until SIGTERM/SIGINT and always closes
its session and recording. The work runs in a worker child (runtime/services/worker.py); this process
only checks requests, watches the worker and answers, so a signal ends it at once even mid-request."""
from __future__ import annotations

import functools
import signal
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import rerun as rr
import yaml
import zenoh
from pydantic import ValidationError

from runtime.config.loader import anchor_modules
from runtime.services.config import SERVICE_NAMES, ServicesConfig
from runtime.services.recording import close_service_recording, open_service_recording
from runtime.services.routes import (affordance_routes, affordance_work, max_bytes, perception_routes,
                                     perception_work)
from runtime.services.worker import Worker, WorkerStartError
from transport.keys import Keys
from transport.liveliness import AliveToken
from transport.rpc import Handler, Server
from transport.zenoh_config import service_config

WATCH_S = 0.05  # how often the worker is watched: deadlines are kept to this
DEFAULT_ARMS = ("left", "right")  # robot.yaml's, for a file with a `services:` section only


class ServeError(RuntimeError):
    pass


@dataclass(frozen=True)
class ServeConfig:
    services: ServicesConfig
    arms: tuple[str, ...]  # the robot's arm names: a plan_request's arms must be two of them


def load_serve_config(config_path: Path) -> ServeConfig:
    """The `services:` mapping of a robot.yaml (absent: defaults), its policy looked up beside the file
    first as the loader does, and the names of its `arms:`. Until the runtime's strict loader takes
    over, the rest of the file is not checked here."""
    try:
        document = yaml.safe_load(config_path.read_text()) or {}
    except (OSError, yaml.YAMLError) as error:
        raise ServeError(f"{config_path}: cannot read ({error})") from None
    if not isinstance(document, dict):
        raise ServeError(f"{config_path}: the top level must be a mapping")
    anchor_modules(document, config_path.parent)
    try:
        services = ServicesConfig.model_validate(document.get("services") or {})
    except ValidationError as error:
        raise ServeError(f"{config_path}: services: {error}") from None
    return ServeConfig(services=services, arms=_arm_names(document.get("arms"), config_path))


def _arm_names(arms: Any, config_path: Path) -> tuple[str, ...]:
    if arms is None:
        return DEFAULT_ARMS
    names = [arm.get("name") if isinstance(arm, dict) else None for arm in arms] if isinstance(arms, list) else []
    if not names or not all(isinstance(name, str) and name for name in names):
        raise ServeError(f"{config_path}: arms: must be a list of arms, each with a `name`")
    return tuple(names)


def _build(kind: str, config: ServeConfig) -> functools.partial:
    """What the worker calls to make its work (picklable: it crosses to the spawned child)."""
    if kind == "perception":
        return functools.partial(perception_work, config.services.perception)
    return functools.partial(affordance_work, config.services.affordance, config.arms)


def _routes(kind: str, config: ServeConfig, recording: rr.RecordingStream | None, worker: Worker
            ) -> dict[str, Handler]:
    keys = Keys(config.services.prefix)
    if kind == "perception":
        return perception_routes(config.services.perception, recording, keys, worker)
    return affordance_routes(recording, keys, config.arms, worker)


def serve(kind: str, config_path: Path, recording_id: str | None = None, rrd: Path | None = None) -> int:
    """Run the `kind` service until told to stop; returns the process exit code."""
    if kind not in SERVICE_NAMES:
        raise ServeError(f"unknown service {kind!r}; choose one of {', '.join(SERVICE_NAMES)}")
    config = load_serve_config(config_path)
    services = config.services
    stop = threading.Event()
    for signum in (signal.SIGTERM, signal.SIGINT):
        signal.signal(signum, lambda *_: stop.set())
    recording = open_service_recording(recording_id, rrd)
    worker = Worker(kind, _build(kind, config), services.deadline(kind))
    try:
        endpoint = services.endpoint(kind)
        try:
            session = zenoh.open(service_config(endpoint))
        except zenoh.ZError as error:
            raise ServeError(f"{kind} service cannot listen on {endpoint} (services.{kind}.endpoint): "
                             f"{error}") from None
        with session:
            try:
                worker.wait_ready(stop)
            except WorkerStartError as error:
                raise ServeError(str(error)) from None
            keys = Keys(services.prefix)
            server = Server(session, _routes(kind, config, recording, worker), max_bytes(kind, keys))
            token = AliveToken(session, keys, kind)
            token.hold(worker.watch())
            if not stop.is_set():
                print(f"{kind} service ready on {endpoint} under '{services.prefix}/{kind}' "
                      f"(worker {worker.pid}, deadline {worker.deadline_s:g} s)", flush=True)
            while not stop.wait(WATCH_S):
                token.hold(worker.watch())
            token.hold(False)
            worker.stop()
            server.close()
    finally:
        worker.stop()
        close_service_recording(recording)
    return 0
