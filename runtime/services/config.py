"""The `services:` section of robot.yaml: how the runtime reaches perception and inference. Each
service's own settings are its layer's type (perception.config, models.config); this aggregates them."""
from __future__ import annotations

import re
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from models.config import AffordanceServiceConfig
from perception.config import PerceptionServiceConfig


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class LivelinessConfig(_Strict):
    startup_timeout_s: float = Field(30.0, gt=0, description="launch: auto waits this long for a child's token")
    connect_timeout_s: float = Field(2.0, gt=0, description="launch: external waits this long for tokens")


SERVICE_NAMES = ("perception", "affordance")


class ServicesConfig(_Strict):
    launch: Literal["auto", "external", "inprocess"] = "auto"
    prefix: str = "biassemble"
    request_timeout_s: float = Field(5.0, gt=0)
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
