"""The `services:` section of robot.yaml: how the runtime reaches perception and inference. Each
service's own settings are its layer's type (perception.config, models.config); this aggregates them."""
from __future__ import annotations

import re
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from models.config import AffordanceServiceConfig
from perception.config import PerceptionServiceConfig
from perception.messages import MAX_PART_POINTS


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class LivelinessConfig(_Strict):
    startup_timeout_s: float = Field(30.0, gt=0, description="launch: auto waits this long for a child's token")
    connect_timeout_s: float = Field(2.0, gt=0, description="launch: external waits this long for tokens")


class DeadlinesConfig(_Strict):
    """How long a service may take over one request, from its arrival to the reply: past it the work is
    stopped and the reply is an error on field `deadline`. Each must stay below request_timeout_s, so
    that the runtime hears that reply; a healthy request takes ~0.1 s (perception, 640x480) and ~2 s (the
    heuristic plan on 2048 points, on a busy 2-core machine)."""

    perception: float = Field(4.5, gt=0)
    affordance: float = Field(4.5, gt=0)


SERVICE_NAMES = ("perception", "affordance")


class ServicesConfig(_Strict):
    launch: Literal["auto", "external", "inprocess"] = "auto"
    prefix: str = "biassemble"
    request_timeout_s: float = Field(5.0, gt=0)
    deadline_s: DeadlinesConfig = DeadlinesConfig()
    liveliness: LivelinessConfig = LivelinessConfig()
    perception: PerceptionServiceConfig = PerceptionServiceConfig()
    affordance: AffordanceServiceConfig = AffordanceServiceConfig()

    @field_validator("prefix")
    @classmethod
    def _prefix(cls, value: str) -> str:
        if not re.fullmatch(r"[A-Za-z0-9_\-]+(/[A-Za-z0-9_\-]+)*", value):
            raise ValueError(f"prefix {value!r} must be non-empty key chunks like 'biassemble' or 'lab/cell1' "
                             "(letters, digits, '_', '-', separated by '/'; no wildcards)")
        return value

    @model_validator(mode="after")
    def _distinct_endpoints(self) -> ServicesConfig:
        if self.perception.endpoint == self.affordance.endpoint:
            raise ValueError(f"perception.endpoint and affordance.endpoint are both {self.perception.endpoint}; "
                             "each service needs its own listen endpoint")
        return self

    @model_validator(mode="after")
    def _deadlines_below_timeout(self) -> ServicesConfig:
        for name in SERVICE_NAMES:
            deadline = getattr(self.deadline_s, name)
            if deadline >= self.request_timeout_s:
                raise ValueError(f"deadline_s.{name}={deadline:g} must be below request_timeout_s="
                                 f"{self.request_timeout_s:g}, or the runtime gives up before the service's reply")
        return self

    @model_validator(mode="after")
    def _clouds_within_bounds(self) -> ServicesConfig:
        if self.perception.n_points > MAX_PART_POINTS:
            raise ValueError(f"perception.n_points={self.perception.n_points} is over the {MAX_PART_POINTS} points "
                             "per part a plan_request may carry (docs/messages.md, Bounds)")
        return self

    def deadline(self, service: str) -> float:
        self.service(service)  # an unknown name raises
        return float(getattr(self.deadline_s, service))

    def endpoint(self, service: str) -> str:
        return self.service(service).endpoint

    def endpoints(self, services: tuple[str, ...]) -> list[str]:
        return [self.endpoint(name) for name in services]

    def service(self, service: str) -> PerceptionServiceConfig | AffordanceServiceConfig:
        if service == "perception":
            return self.perception
        if service == "affordance":
            return self.affordance
        raise ValueError(f"unknown service {service!r}; known: {', '.join(SERVICE_NAMES)}")
