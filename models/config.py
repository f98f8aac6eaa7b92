"""The inference service's settings (`services.affordance` in robot.yaml): where it listens and which
policy plans (a registered name, an import path 'pkg.module:Class', or a file 'path/to/module.py:Class'),
with that policy's own parameters."""
from __future__ import annotations

import re
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, field_validator

from transport.endpoints import check_endpoint

_POLICY = re.compile(r"[A-Za-z_][\w.]*(:[A-Za-z_]\w*)?|[^:]+\.py:[A-Za-z_]\w*")


class AffordanceServiceConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    endpoint: str = "tcp/127.0.0.1:7448"
    policy: str = Field("heuristic", description="a registered name, 'pkg.module:Class' or 'path/module.py:Class'")
    params: dict[str, Any] = Field(default_factory=dict, description="validated by the policy's own Params model")

    _endpoint = field_validator("endpoint")(check_endpoint)

    @field_validator("policy")
    @classmethod
    def _policy_name(cls, value: str) -> str:
        if not _POLICY.fullmatch(value):
            raise ValueError(f"policy {value!r} must be a name like 'heuristic', an import path like "
                             "'pkg.module:Class' or a file like 'path/to/module.py:Class'")
        return value
