"""A language-neutral message codec: a JSON header for the record, raw little-endian bytes for arrays.

Wire layout (docs/messages.md has the full description):

    b"BIAS" | u16 LE schema version | u32 LE header length H | H bytes UTF-8 JSON header | data

The header is `{"kind": str, "body": record, "arrays": [{"dtype", "shape", "offset", "nbytes"}]}`. A
record is JSON (objects, lists, strings, finite numbers, booleans, null) where an array appears as
`{"$array": i}`, an index into `arrays`; `offset` counts from the start of the data region. No pickle,
nothing executable: a decoder in any language needs a JSON parser and a byte buffer.
"""
from __future__ import annotations

import json
import math
import struct
from dataclasses import dataclass
from typing import Any

import numpy as np

MAGIC = b"BIAS"
SCHEMA_VERSION = 1
_PREAMBLE = struct.Struct("<4sHI")
_ALIGN = 8
# The JSON header holds names and small records only (arrays travel in the data region): a bigger one is
# refused before it is parsed.
MAX_HEADER_BYTES = 1 << 20
# Little-endian numeric types only: what numpy, C, Rust and JavaScript typed arrays all read directly.
ALLOWED_DTYPES = frozenset({"|b1", "|u1", "|i1", "<u2", "<i2", "<u4", "<i4", "<u8", "<i8", "<f4", "<f8"})


class RequestError(ValueError):
    """A request the service refuses; `field` names the part of it that is wrong. Servers turn it
    into an error reply."""

    def __init__(self, field: str, problem: str) -> None:
        super().__init__(f"{field}: {problem}" if field else problem)
        self.field = field
        self.problem = problem


class CodecError(RequestError):
    """A payload that cannot be read or does not hold what the message needs."""


@dataclass(frozen=True)
class Message:
    kind: str
    version: int
    body: Any


def encode(kind: str, body: Any) -> bytes:
    """Serialise `body` (nested dicts/lists of scalars, strings and numpy arrays) as a `kind` message."""
    arrays: list[dict[str, Any]] = []
    chunks: list[bytes] = []
    cursor = 0

    def walk(value: Any, path: str) -> Any:
        nonlocal cursor
        if isinstance(value, np.ndarray):
            array = np.ascontiguousarray(value)
            if array.dtype.byteorder == ">" or (array.dtype.byteorder == "=" and np.little_endian is False):
                array = array.astype(array.dtype.newbyteorder("<"))
            dtype = array.dtype.str
            if dtype not in ALLOWED_DTYPES:
                raise CodecError(path, f"dtype {array.dtype} cannot be sent; use one of {sorted(ALLOWED_DTYPES)}")
            data = array.tobytes()
            pad = (-cursor) % _ALIGN
            if pad:
                chunks.append(b"\0" * pad)
                cursor += pad
            arrays.append({"dtype": dtype, "shape": list(array.shape), "offset": cursor, "nbytes": len(data)})
            chunks.append(data)
            cursor += len(data)
            return {"$array": len(arrays) - 1}
        if isinstance(value, dict):
            out = {}
            for key, item in value.items():
                if not isinstance(key, str):
                    raise CodecError(path, f"record keys must be strings, got {key!r}")
                out[key] = walk(item, f"{path}.{key}" if path else key)
            return out
        if isinstance(value, (list, tuple)):
            return [walk(item, f"{path}[{i}]") for i, item in enumerate(value)]
        if isinstance(value, (bool, np.bool_)):
            return bool(value)
        if isinstance(value, (int, np.integer)):
            return int(value)
        if isinstance(value, (float, np.floating)):
            if not math.isfinite(value):
                raise CodecError(path, f"scalar {value} is not finite")
            return float(value)
        if value is None or isinstance(value, str):
            return value
        raise CodecError(path, f"type {type(value).__name__} cannot be sent")

    record = walk(body, "")
    header = json.dumps({"kind": kind, "body": record, "arrays": arrays}, allow_nan=False,
                        separators=(",", ":")).encode()
    return b"".join([_PREAMBLE.pack(MAGIC, SCHEMA_VERSION, len(header)), header, *chunks])


def decode(data: bytes | bytearray | memoryview, expected_kind: str | None = None,
           max_bytes: int | None = None) -> Message:
    """Parse a message of at most `max_bytes`; arrays come back as read-only views into `data`. Raises
    CodecError."""
    buffer = memoryview(data)
    if len(buffer) == 0:
        raise CodecError("payload", "empty payload")
    if max_bytes is not None and len(buffer) > max_bytes:
        what = f"a {expected_kind!r} message" if expected_kind else "a message"
        raise CodecError("payload", too_big(len(buffer), max_bytes, what))
    if len(buffer) < _PREAMBLE.size:
        raise CodecError("payload", f"{len(buffer)} bytes is shorter than the {_PREAMBLE.size}-byte preamble")
    magic, version, header_len = _PREAMBLE.unpack_from(buffer)
    if magic != MAGIC:
        raise CodecError("payload", f"does not start with {MAGIC!r} (got {bytes(magic)!r}): not a BiAssemble message")
    if version != SCHEMA_VERSION:
        raise CodecError("version", f"schema version {version} is not supported (this side speaks {SCHEMA_VERSION})")
    start = _PREAMBLE.size
    if header_len > MAX_HEADER_BYTES:
        raise CodecError("header", f"header length {header_len} is over the limit of {MAX_HEADER_BYTES} bytes")
    if start + header_len > len(buffer):
        raise CodecError("header", f"header length {header_len} runs past the end of the {len(buffer)}-byte payload")
    try:
        header = json.loads(bytes(buffer[start:start + header_len]))
    except (UnicodeDecodeError, json.JSONDecodeError) as error:
        raise CodecError("header", f"not valid JSON ({error})") from None
    except RecursionError:
        raise CodecError("header", "nested too deeply") from None
    if not isinstance(header, dict) or not {"kind", "body", "arrays"} <= header.keys():
        raise CodecError("header", "must be an object with 'kind', 'body' and 'arrays'")
    kind = header["kind"]
    if expected_kind is not None and kind != expected_kind:
        raise CodecError("kind", f"expected a {expected_kind!r} message, got {kind!r}")
    views = _arrays(header["arrays"], buffer[start + header_len:])

    def walk(value: Any, path: str) -> Any:
        if isinstance(value, dict):
            if value.keys() == {"$array"}:
                index = value["$array"]
                if not isinstance(index, int) or not 0 <= index < len(views):
                    raise CodecError(path, f"array reference {index!r} is out of range")
                return views[index]
            return {key: walk(item, f"{path}.{key}" if path else key) for key, item in value.items()}
        if isinstance(value, list):
            return [walk(item, f"{path}[{i}]") for i, item in enumerate(value)]
        if isinstance(value, float) and not math.isfinite(value):
            raise CodecError(path, f"scalar {value} is not finite")
        return value

    try:
        body = walk(header["body"], "")
    except RecursionError:
        raise CodecError("header", "nested too deeply") from None
    return Message(kind=str(kind), version=version, body=body)


def too_big(size: int, max_bytes: int, what: str) -> str:
    return f"{size} bytes is over the limit of {max_bytes} bytes for {what}"


def _arrays(specs: Any, data: memoryview) -> list[np.ndarray]:
    if not isinstance(specs, list):
        raise CodecError("arrays", "must be a list")
    views = []
    for i, spec in enumerate(specs):
        where = f"arrays[{i}]"
        try:
            dtype, shape, offset, nbytes = spec["dtype"], spec["shape"], spec["offset"], spec["nbytes"]
        except (TypeError, KeyError):
            raise CodecError(where, "needs 'dtype', 'shape', 'offset' and 'nbytes'") from None
        if dtype not in ALLOWED_DTYPES:
            raise CodecError(where, f"dtype {dtype!r} is not allowed; use one of {sorted(ALLOWED_DTYPES)}")
        if not isinstance(shape, list) or not all(isinstance(n, int) and n >= 0 for n in shape):
            raise CodecError(where, f"shape {shape!r} must be a list of non-negative integers")
        itemsize = np.dtype(dtype).itemsize
        count = math.prod(shape)
        if nbytes != count * itemsize:
            raise CodecError(where, f"nbytes {nbytes} does not match shape {shape} of {dtype} ({count * itemsize})")
        if not isinstance(offset, int) or offset < 0 or offset + nbytes > len(data):
            raise CodecError(where, f"bytes [{offset}, {offset}+{nbytes}) lie outside the {len(data)}-byte data")
        views.append(np.frombuffer(data, dtype=dtype, count=count, offset=offset).reshape(shape))
    return views
