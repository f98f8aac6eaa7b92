"""transport/rpc.py's Server in one process over real Zenoh on loopback: handlers run off Zenoh's
callback thread, an oversized payload and a request past MAX_PENDING are refused at once."""
from __future__ import annotations

import socket
import threading
import time
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor

import pytest
import zenoh

from transport.rpc import BUSY, MAX_PENDING, Client, Server, ServiceError
from transport.zenoh_config import client_config, service_config

KEY = "test_server/slow"


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def served() -> Iterator[tuple[Client, threading.Event, Server]]:
    """A client of a server whose handler blocks until the event is set (payload b"now": at once)."""
    release = threading.Event()

    def handler(payload: bytes) -> bytes:
        if payload != b"now":
            release.wait(10)
        return payload

    endpoint = f"tcp/127.0.0.1:{_port()}"
    with zenoh.open(service_config(endpoint)) as service, zenoh.open(client_config([endpoint])) as client:
        server = Server(service, {KEY: handler}, max_bytes={KEY: 1000})
        try:
            time.sleep(0.3)  # the client has dialled the service
            yield Client(client), release, server
        finally:
            release.set()
            server.close()


def _pending(server: Server, count: int, timeout_s: float = 5.0) -> None:
    """Wait until `count` requests are pending at the server (a loaded machine delivers them late)."""
    deadline = time.monotonic() + timeout_s
    while server._pending != count:
        assert time.monotonic() < deadline, f"{server._pending} requests pending, not {count}, after {timeout_s} s"
        time.sleep(0.01)


def test_a_blocked_handler_leaves_the_server_answering(served):
    client, release, server = served
    with ThreadPoolExecutor(MAX_PENDING) as pool:
        waiting = [pool.submit(client.call, KEY, b"wait", 5.0) for _ in range(MAX_PENDING - 1)]
        _pending(server, MAX_PENDING - 1)
        assert client.call(KEY, b"now", 1.0) == b"now"  # the eighth handler thread
        _pending(server, MAX_PENDING - 1)  # its handler has ended
        blocked = pool.submit(client.call, KEY, b"wait", 5.0)
        _pending(server, MAX_PENDING)
        started = time.monotonic()
        with pytest.raises(ServiceError, match=f"{MAX_PENDING} requests are pending already") as info:
            client.call(KEY, b"now", 1.0)
        assert info.value.field == BUSY and time.monotonic() - started < 0.5
        with pytest.raises(ServiceError, match="1001 bytes is over the limit of 1000 bytes for test_server/slow"):
            client.call(KEY, bytes(1001), 1.0)
        release.set()
        assert [f.result(5.0) for f in [*waiting, blocked]] == [b"wait"] * MAX_PENDING
    assert client.call(KEY, b"now", 1.0) == b"now"
