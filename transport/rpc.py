"""Request/reply over Zenoh queryables, with errors as values and timeouts that never hang."""
from __future__ import annotations

import sys
import traceback
from collections.abc import Callable

import zenoh

from transport.codec import CodecError, RequestError, decode, encode

Handler = Callable[[bytes], bytes]
ERROR = "error"  # the kind of an error reply: {"field": the bad part of the request, "message": why}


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
    serving."""

    def __init__(self, session: zenoh.Session, routes: dict[str, Handler]) -> None:
        self._queryables = [session.declare_queryable(key, self._callback(key, handler), complete=True)
                            for key, handler in routes.items()]

    @staticmethod
    def _callback(key: str, handler: Handler) -> Callable[[zenoh.Query], None]:
        def on_query(query: zenoh.Query) -> None:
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
        return on_query

    def close(self) -> None:
        for queryable in self._queryables:
            queryable.undeclare()
        self._queryables.clear()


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
