"""The `services:` section of robot.yaml: how the runtime reaches perception and inference."""
from __future__ import annotations

import re
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

_ENDPOINT = re.compile(r"^tcp/(?P<host>[^:/\s]+):(?P<port>\d+)$")


def _check_endpoint(value: str) -> str:
    match = _ENDPOINT.match(value)
    if match is None:
        raise ValueError(f"endpoint {value!r} must look like 'tcp/HOST:PORT', e.g. 'tcp/127.0.0.1:7447'")
    port = int(match["port"])
    if not 1 <= port <= 65535:
        raise ValueError(f"endpoint {value!r}: port {port} is outside 1-65535")
    return value


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class LivelinessConfig(_Strict):
    startup_timeout_s: float = Field(30.0, gt=0, description="launch: auto waits this long for a child's token")
    connect_timeout_s: float = Field(2.0, gt=0, description="launch: external waits this long for tokens")


class WorkspaceBox(_Strict):
    """Axis-aligned box in the world frame (metres); points outside are dropped."""

    min: tuple[float, float, float] = (-1.0, -1.0, -0.5)
    max: tuple[float, float, float] = (1.0, 1.0, 1.5)

    @model_validator(mode="after")
    def _ordered(self) -> WorkspaceBox:
        for axis, lo, hi in zip("xyz", self.min, self.max):
            if not lo < hi:
                raise ValueError(f"workspace: min.{axis}={lo} must be below max.{axis}={hi}")
        return self


class PerceptionServiceConfig(_Strict):
    endpoint: str = "tcp/127.0.0.1:7447"
    n_points: int = Field(2048, ge=16, le=65536, description="points per part after farthest-point sampling")
    min_part_points: int = Field(32, ge=3, description="a part with fewer visible points is an error")
    normal_window: int = Field(2, ge=1, le=6, description="half-size (pixels) of the normal-fitting window")
    max_depth_jump_m: float = Field(0.01, gt=0, description="neighbours farther in depth are not the same surface")
    workspace: WorkspaceBox = WorkspaceBox()

    _endpoint = field_validator("endpoint")(_check_endpoint)


class AffordanceServiceConfig(_Strict):
    endpoint: str = "tcp/127.0.0.1:7448"
    policy: str = Field("heuristic", description="a registered policy name or a dotted path 'pkg.module:Class'")
    params: dict[str, Any] = Field(default_factory=dict, description="validated by the policy's own Params model")

    _endpoint = field_validator("endpoint")(_check_endpoint)

    @field_validator("policy")
    @classmethod
    def _policy_name(cls, value: str) -> str:
        if not re.fullmatch(r"[A-Za-z_][\w.]*(:[A-Za-z_]\w*)?", value):
            raise ValueError(f"policy {value!r} must be a name like 'heuristic' or a path like 'pkg.module:Class'")
        return value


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

    def service(self, service: str) -> PerceptionServiceConfig | AffordanceServiceConfig:
        if service == "perception":
            return self.perception
        if service == "affordance":
            return self.affordance
        raise ValueError(f"unknown service {service!r}; known: {', '.join(SERVICE_NAMES)}")
