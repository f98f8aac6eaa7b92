"""Liveliness: every service holds a token; the runtime's monitor sees tokens come and go."""
from __future__ import annotations

import threading
import time

import zenoh

from transport.keys import Keys


def declare_alive(session: zenoh.Session, keys: Keys, service: str) -> zenoh.LivelinessToken:
    """The token that tells everyone `service` runs; it vanishes with the session or the process."""
    return session.liveliness().declare_token(keys.alive(service))


class AliveToken:
    """`service`'s token, held while `hold(True)` says it can answer and withdrawn while it cannot; it
    starts withdrawn."""

    def __init__(self, session: zenoh.Session, keys: Keys, service: str) -> None:
        self._session, self._keys, self._service = session, keys, service
        self._token: zenoh.LivelinessToken | None = None

    @property
    def held(self) -> bool:
        return self._token is not None

    def hold(self, alive: bool) -> None:
        if alive and self._token is None:
            self._token = declare_alive(self._session, self._keys, self._service)
        elif not alive and self._token is not None:
            self._token.undeclare()
            self._token = None


class ServiceMonitor:
    """Tracks the tokens of `services`. `lost()` is cheap, non-blocking and thread-safe: the control
    loop polls it every tick."""

    def __init__(self, session: zenoh.Session, keys: Keys, services: tuple[str, ...]) -> None:
        self._keys = keys
        self._services = services
        self._alive: set[str] = set()
        self._seen: set[str] = set()
        self._lost_at: dict[str, float] = {}
        self._changed = threading.Condition()
        self._subscriber = session.liveliness().declare_subscriber(keys.all_alive, self._on_sample, history=True)

    def _on_sample(self, sample: zenoh.Sample) -> None:
        service = self._keys.service_of(str(sample.key_expr))
        with self._changed:
            if sample.kind == zenoh.SampleKind.PUT:
                self._alive.add(service)
                self._seen.add(service)
                self._lost_at.pop(service, None)
            else:
                self._alive.discard(service)
                self._lost_at[service] = time.monotonic()
            self._changed.notify_all()

    def lost(self) -> list[str]:
        """Services that were alive and whose token has gone."""
        with self._changed:
            return [s for s in self._services if s in self._seen and s not in self._alive]

    def lost_at(self, service: str) -> float | None:
        """time.monotonic() when `service`'s token went, if it is gone now."""
        with self._changed:
            return self._lost_at.get(service)

    def missing(self) -> list[str]:
        """Services whose token is not there now (never seen, or lost)."""
        with self._changed:
            return [s for s in self._services if s not in self._alive]

    def wait_alive(self, timeout: float, services: tuple[str, ...] | None = None) -> list[str]:
        """Block until every one of `services` (default: all) is alive or `timeout` s pass; returns
        those still missing (empty when all are up)."""
        wanted = self._services if services is None else services
        deadline = time.monotonic() + timeout
        with self._changed:
            while True:
                missing = [s for s in wanted if s not in self._alive]
                remaining = deadline - time.monotonic()
                if not missing or remaining <= 0:
                    return missing
                self._changed.wait(remaining)

    def close(self) -> None:
        self._subscriber.undeclare()

    def __enter__(self) -> ServiceMonitor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
