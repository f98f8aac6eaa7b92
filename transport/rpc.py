"""Request/reply over Zenoh queryables, with errors as values and timeouts that never hang."""
from __future__ import annotations

import sys
import threading
import traceback
from collections.abc import Callable, Mapping
from concurrent.futures import ThreadPoolExecutor

import zenoh

from transport.codec import CodecError, RequestError, decode, encode, too_big

Handler = Callable[[bytes], bytes]
ERROR = "error"  # the kind of an error reply: {"field": the bad part of the request, "message": why}
BUSY = "busy"  # the error field of a request refused because MAX_PENDING others wait already
MAX_PENDING = 8


class ServiceError(RuntimeError):
    """The service answered with an error reply: `field` names the bad part of the request."""

    def __init__(self, key: str, field: str, message: str) -> None:
        super().__init__(f"{key}: {field + ': ' if field else ''}{message}")
        self.key, self.field, self.message = key, field, message


class ServiceTimeoutError(TimeoutError):
    """No reply within the timeout: the service is slow, stuck or gone mid-request."""


class ServiceUnavailableError(ConnectionError):
    """Nothing serves the key (no queryable matched)."""


class Server:
    """Serves `routes` (key expression -> handler on the request bytes). A handler raising RequestError
    (CodecError included) or anything else yields an error reply naming the problem; the server goes on
    serving.

    Handlers run on a pool of MAX_PENDING threads of the server's own, never on Zenoh's callback thread;
    what that thread does stays constant-time: a payload over its key's `max_bytes` is refused there,
    before it is copied or decoded, and so is a request while MAX_PENDING others are pending."""

    def __init__(self, session: zenoh.Session, routes: Mapping[str, Handler],
                 max_bytes: Mapping[str, int] | None = None) -> None:
        limits = dict(max_bytes or {})
        self._pool = ThreadPoolExecutor(MAX_PENDING, thread_name_prefix="rpc")
        self._lock = threading.Lock()
        self._pending = 0
        self._closed = False
        self._queryables = [session.declare_queryable(key, self._callback(key, handler, limits.get(key)),
                                                      complete=True)
                            for key, handler in routes.items()]

    def _callback(self, key: str, handler: Handler, max_bytes: int | None) -> Callable[[zenoh.Query], None]:
        def on_query(query: zenoh.Query) -> None:
            size = len(query.payload) if query.payload is not None else 0
            refusal = None
            with self._lock:
                if max_bytes is not None and size > max_bytes:
                    refusal = encode_error("payload", too_big(size, max_bytes, key))
                elif self._closed:
                    refusal = encode_error("", "the service is stopping")
                elif self._pending >= MAX_PENDING:
                    refusal = encode_error(BUSY, f"{MAX_PENDING} requests are pending already; try again later")
                else:
                    self._pending += 1
            if refusal is not None:
                with query:
                    query.reply_err(refusal)
                return
            self._pool.submit(self._serve, query, key, handler)
        return on_query

    def _serve(self, query: zenoh.Query, key: str, handler: Handler) -> None:
        try:
            with query:
                payload = query.payload.to_bytes() if query.payload is not None else b""
                try:
                    reply = handler(payload)
                except RequestError as error:
                    query.reply_err(encode_error(error.field, error.problem))
                    return
                except Exception as error:  # a bad request must never take the service down
                    traceback.print_exc(file=sys.stderr)
                    query.reply_err(encode_error("", f"{type(error).__name__}: {error}"))
                    return
                query.reply(key, reply)
        finally:
            with self._lock:
                self._pending -= 1

    def close(self) -> None:
        """Stop taking requests and wait for the pending ones' replies (their handlers must end: a
        service stops its worker first)."""
        with self._lock:
            self._closed = True
        for queryable in self._queryables:
            queryable.undeclare()
        self._queryables.clear()
        self._pool.shutdown(wait=True)


class Client:
    def __init__(self, session: zenoh.Session) -> None:
        self._session = session

    def call(self, key: str, payload: bytes, timeout: float) -> bytes:
        """The first reply's bytes. Raises ServiceError (error reply), ServiceTimeoutError (no reply
        within `timeout` s) or ServiceUnavailableError (nobody serves `key`)."""
        replies = self._session.get(key, payload=payload, timeout=timeout,
                                    target=zenoh.QueryTarget.BEST_MATCHING)
        for reply in replies:
            if reply.ok is not None:
                return reply.ok.payload.to_bytes()
            error = reply.err.payload.to_bytes()
            if error == b"Timeout":
                raise ServiceTimeoutError(f"{key}: no reply within {timeout:g} s")
            field, message = decode_error(error)
            raise ServiceError(key, field, message)
        raise ServiceUnavailableError(f"{key}: no service answers this key (is it running and reachable?)")


def encode_error(field: str, message: str) -> bytes:
    return encode(ERROR, {"field": field, "message": message})


def decode_error(payload: bytes) -> tuple[str, str]:
    """(field, message) of an error reply; a reply that is not one of ours is reported as it is."""
    try:
        body = decode(payload, ERROR).body
        return str(body.get("field", "")), str(body.get("message", ""))
    except CodecError:
        return "", bytes(payload[:500]).decode("utf-8", "replace")
