"""The one way to build a zenoh.Config: a peer with scouting off and only explicit endpoints.

A service listens on its own endpoint; the runtime (and any client) connects to the endpoints of the
services it uses. Nothing listens on a wildcard address and nothing is discovered by multicast, so by
default all traffic stays on loopback; pointing an endpoint at another host moves a service there.
"""
from __future__ import annotations

import json

import zenoh

# A lost service is redialled quickly so a restarted one is reachable again within a fraction of a second.
_RETRY = {"period_init_ms": 100, "period_max_ms": 500, "period_increase_factor": 1.5}


def _base(listen: list[str], connect: list[str]) -> zenoh.Config:
    config = zenoh.Config()
    config.insert_json5("mode", json.dumps("peer"))
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("scouting/gossip/enabled", "false")
    config.insert_json5("listen/endpoints", json.dumps(listen))
    config.insert_json5("connect/endpoints", json.dumps(connect))
    config.insert_json5("connect/retry", json.dumps(_RETRY))
    return config


def service_config(endpoint: str) -> zenoh.Config:
    """The session of a service process: listens on its endpoint only."""
    return _base(listen=[endpoint], connect=[])


def client_config(endpoints: list[str]) -> zenoh.Config:
    """A client's session (the runtime's): dials every listed service endpoint, listens nowhere."""
    return _base(listen=[], connect=list(endpoints))


def control_publisher(session: zenoh.Session, key: str) -> zenoh.Publisher:
    """A publisher for what is sent every control tick (set points, arm states): sent at once rather than
    batched (`express`), ahead of the other traffic (`REAL_TIME`), and dropped rather than queued when the
    link is congested (a late set point is worth nothing: the receiver's time-to-live drops it anyway)."""
    return session.declare_publisher(key, express=True, priority=zenoh.Priority.REAL_TIME,
                                     congestion_control=zenoh.CongestionControl.DROP)
