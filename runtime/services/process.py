"""One service process (`runtime serve perception|affordance robot.yaml`): it listens on its endpoint,
holds its liveliness token, serves until SIGTERM/SIGINT and always closes its session and recording."""
from __future__ import annotations

import signal
import threading
from pathlib import Path

import rerun as rr
import yaml
import zenoh
from pydantic import ValidationError

from models.service import AffordanceService
from perception.service import PerceptionService
from runtime.config.loader import anchor_modules
from runtime.registry import ResolveError, make_policy
from runtime.services.config import SERVICE_NAMES, ServicesConfig
from runtime.services.recording import close_service_recording, open_service_recording
from transport.keys import Keys
from transport.liveliness import declare_alive
from transport.rpc import Handler, Server
from transport.zenoh_config import service_config


class ServeError(RuntimeError):
    pass


def load_services_config(config_path: Path) -> ServicesConfig:
    """The `services:` mapping of a robot.yaml (absent: defaults), its policy looked up beside the file
    first as the loader does. Until the runtime's strict loader takes over, the rest of the file is not
    checked here."""
    try:
        document = yaml.safe_load(config_path.read_text()) or {}
    except (OSError, yaml.YAMLError) as error:
        raise ServeError(f"{config_path}: cannot read ({error})") from None
    if not isinstance(document, dict):
        raise ServeError(f"{config_path}: the top level must be a mapping")
    anchor_modules(document, config_path.parent)
    try:
        return ServicesConfig.model_validate(document.get("services") or {})
    except ValidationError as error:
        raise ServeError(f"{config_path}: services: {error}") from None


def _routes(kind: str, services: ServicesConfig, recording: rr.RecordingStream | None) -> dict[str, Handler]:
    keys = Keys(services.prefix)
    if kind == "perception":
        return PerceptionService(services.perception, recording).routes(keys)
    try:
        policy = make_policy(services.affordance.policy, services.affordance.params)
    except ResolveError as error:
        raise ServeError(f"services.affordance: {error}") from None
    return AffordanceService(policy, recording).routes(keys)


def serve(kind: str, config_path: Path, recording_id: str | None = None, rrd: Path | None = None) -> int:
    """Run the `kind` service until told to stop; returns the process exit code."""
    if kind not in SERVICE_NAMES:
        raise ServeError(f"unknown service {kind!r}; choose one of {', '.join(SERVICE_NAMES)}")
    services = load_services_config(config_path)
    stop = threading.Event()
    for signum in (signal.SIGTERM, signal.SIGINT):
        signal.signal(signum, lambda *_: stop.set())
    recording = open_service_recording(recording_id, rrd)
    try:
        routes = _routes(kind, services, recording)
        endpoint = services.endpoint(kind)
        try:
            session = zenoh.open(service_config(endpoint))
        except zenoh.ZError as error:
            raise ServeError(f"{kind} service cannot listen on {endpoint} (services.{kind}.endpoint): {error}") from None
        with session:
            server = Server(session, routes)
            token = declare_alive(session, Keys(services.prefix), kind)
            print(f"{kind} service ready on {endpoint} under '{services.prefix}/{kind}'", flush=True)
            while not stop.wait(0.2):
                pass
            token.undeclare()
            server.close()
    finally:
        close_service_recording(recording)
    return 0

