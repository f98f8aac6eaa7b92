"""The endpoints the services listen on and the runtime dials: explicit `tcp/HOST:PORT` locators."""
from __future__ import annotations

import re

_ENDPOINT = re.compile(r"^tcp/(?P<host>[^:/\s]+):(?P<port>\d+)$")


def check_endpoint(value: str) -> str:
    """`value` if it is an endpoint these configs accept ('tcp/HOST:PORT'); else a ValueError saying so."""
    match = _ENDPOINT.match(value)
    if match is None:
        raise ValueError(f"endpoint {value!r} must look like 'tcp/HOST:PORT', e.g. 'tcp/127.0.0.1:7447'")
    port = int(match["port"])
    if not 1 <= port <= 65535:
        raise ValueError(f"endpoint {value!r}: port {port} is outside 1-65535")
    return value
