"""Every Zenoh key expression the services use, under the configured prefix (see docs/messages.md)."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Keys:
    prefix: str

    def alive(self, service: str) -> str:
        """The liveliness token a running service holds."""
        return f"{self.prefix}/{service}/alive"

    @property
    def all_alive(self) -> str:
        return f"{self.prefix}/*/alive"

    @property
    def observe(self) -> str:
        """Query: a Frame in, the Observation made from it out."""
        return f"{self.prefix}/perception/observe"

    @property
    def latest_observation(self) -> str:
        """Query: no payload in, the last Observation the perception service produced out."""
        return f"{self.prefix}/perception/latest"

    @property
    def plan(self) -> str:
        """Query: a PlanRequest in, an AssemblyPlan out."""
        return f"{self.prefix}/affordance/plan"

    def service_of(self, alive_key: str) -> str:
        """'biassemble/perception/alive' -> 'perception'."""
        head, _, service_and_tail = alive_key.rpartition("/alive")[0].rpartition("/")
        return service_and_tail if head == self.prefix else ""
