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
def served() -> Iterator[tuple[Client, threading.Event]]:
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
            yield Client(client), release
        finally:
            release.set()
            server.close()


def test_a_blocked_handler_leaves_the_server_answering(served):
    client, release = served
    with ThreadPoolExecutor(MAX_PENDING) as pool:
        waiting = [pool.submit(client.call, KEY, b"wait", 5.0) for _ in range(MAX_PENDING - 1)]
        time.sleep(0.3)
        assert client.call(KEY, b"now", 1.0) == b"now"  # the eighth handler thread
        blocked = pool.submit(client.call, KEY, b"wait", 5.0)
        time.sleep(0.3)
        started = time.monotonic()
        with pytest.raises(ServiceError, match=f"{MAX_PENDING} requests are pending already") as info:
            client.call(KEY, b"now", 1.0)
        assert info.value.field == BUSY and time.monotonic() - started < 0.5
        with pytest.raises(ServiceError, match="1001 bytes is over the limit of 1000 bytes for test_server/slow"):
            client.call(KEY, bytes(1001), 1.0)
        release.set()
        assert [f.result(5.0) for f in [*waiting, blocked]] == [b"wait"] * MAX_PENDING
    assert client.call(KEY, b"now", 1.0) == b"now"
