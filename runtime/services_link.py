"""The runtime's side of perception and planning: in-process calls, or Zenoh services (started by us
with `launch: auto`, or already running with `launch: external`), behind one small surface that
skills reach through `SkillContext.observe()` / `.policy()`. The episode polls `lost()` every tick."""
from __future__ import annotations

from contextlib import ExitStack
from pathlib import Path

from hw.types import Frame
from models.planner import Policy
from models.service import ServicePolicy
from perception.clouds import PerceptionError, part_clouds
from perception.observation import Observation
from perception.service import PerceptionClient
from runtime.config.schema import RobotConfig
from runtime.registry import make_policy
from runtime.services.launch import ServiceConnection, connect_services
from transport.rpc import ServiceError


class ServiceLost(RuntimeError):
    """A service's liveliness token disappeared mid-episode."""


class Services:
    def __init__(self, cfg: RobotConfig, config_path: Path, run_dir: Path, recording_id: str | None):
        self.cfg = cfg.services
        self._config_path, self._run_dir, self._recording_id = config_path, run_dir, recording_id
        self._stack = ExitStack()
        self._conn: ServiceConnection | None = None
        self._policies: dict[str, Policy] = {}

    def __enter__(self) -> "Services":
        if self.cfg.launch != "inprocess":
            self._conn = self._stack.enter_context(connect_services(
                self._config_path, self.cfg, recording_id=self._recording_id, run_dir=self._run_dir))
        return self

    def __exit__(self, *exc) -> None:
        self._stack.close()
        self._conn = None

    @property
    def remote(self) -> bool:
        return self._conn is not None

    def lost(self) -> list[str]:
        return self._conn.monitor.lost() if self._conn is not None else []

    def observe(self, frame: Frame) -> Observation:
        if self._conn is None:
            return part_clouds(frame, self.cfg.perception)
        try:
            return PerceptionClient(self._conn.client, self._conn.keys, self._conn.timeout_s).observe(frame)
        except ServiceError as exc:
            # The service refused this frame (e.g. a part out of view): the same outcome, and the same
            # exception, as perception in-process. Timeouts and lost services stay what they are.
            raise PerceptionError(f"perception service: {exc.message} ({exc.field})") from None

    def policy(self, name: str) -> Policy:
        if name not in self._policies:
            self._policies[name] = self._make_policy(name)
        return self._policies[name]

    def _make_policy(self, name: str) -> Policy:
        if name == "service":
            if self._conn is None:
                raise ValueError("a skill asks for the 'service' policy but services.launch is 'inprocess'; "
                                 "set services.launch to auto or external")
            return ServicePolicy(self._conn.client, self._conn.keys, self._conn.timeout_s)
        params = self.cfg.affordance.params if name == self.cfg.affordance.policy else {}
        return make_policy(name, params)
