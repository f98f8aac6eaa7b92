"""Fixed binary layouts for the messages sent every control tick (the robot bridges' set points and
states): struct-packed, no JSON, so that a message is encoded or decoded in microseconds rather than the
JSON codec's ~0.1 ms (transport/codec.py), which the control loop's round trip cannot afford.

Wire layout (docs/messages.md, "Robot bridge messages"):

    b"BIAF" | u16 LE schema version | u16 LE kind length K | K bytes UTF-8 kind | numbers | strings

`numbers` packs the layout's numeric fields in their declared order, little-endian, without padding:
`f8` a finite float64, `i8` an int64, `bool` one byte (0 or 1), `f8[n]` n finite float64s, `f8?` one
presence byte then a float64 (0.0 when absent). `strings` follow in their declared order: `str` as a
u16 LE byte length and UTF-8 bytes, `str[]` as a u16 LE count and that many `str`. Nothing may follow.
"""
from __future__ import annotations

import math
import struct
from collections.abc import Sequence
from typing import Any

import numpy as np

from transport.codec import CodecError

MAGIC = b"BIAF"
SCHEMA_VERSION = 1
_PREAMBLE = struct.Struct("<4sHH")
_U16 = struct.Struct("<H")
_NUMERIC = {"f8": "d", "i8": "q", "bool": "?", "f8?": "?d"}
_STRINGS = ("str", "str[]")


def _array_size(kind: str) -> int | None:
    """n for an `f8[n]` field, None for the other kinds."""
    if kind.startswith("f8[") and kind.endswith("]") and kind[3:-1].isdigit():
        return int(kind[3:-1])
    return None


class Layout:
    """One message kind's fields, as (name, type) pairs: numeric types first, then `str` / `str[]`.
    `encode` takes and `decode` returns a dict of every field (arrays as float64 numpy arrays, absent
    `f8?` as None, `str[]` as a tuple); a missing, wrong or non-finite value is a CodecError naming it."""

    def __init__(self, kind: str, fields: Sequence[tuple[str, str]]) -> None:
        self.kind = kind
        self.fields = tuple(fields)
        numbers = [(name, t) for name, t in self.fields if t not in _STRINGS]
        self._strings = [(name, t) for name, t in self.fields if t in _STRINGS]
        if self.fields != tuple(numbers + self._strings):
            raise ValueError(f"layout {kind!r}: numeric fields come before the string fields")
        self._numbers = [(name, t, _array_size(t)) for name, t in numbers]  # size: n of an f8[n], else None
        codes = []
        for name, t, size in self._numbers:
            if t not in _NUMERIC and size is None:
                raise ValueError(f"layout {kind!r}: field {name!r} has unknown type {t!r}")
            codes.append(f"{size}d" if size is not None else _NUMERIC[t])
        self._struct = struct.Struct("<" + "".join(codes))
        kind_bytes = kind.encode()
        self._head = _PREAMBLE.pack(MAGIC, SCHEMA_VERSION, len(kind_bytes)) + kind_bytes

    # -- encode ----------------------------------------------------------------------------------------
    def encode(self, values: dict[str, Any]) -> bytes:
        flat: list[Any] = []
        for name, t, size in self._numbers:
            value = _get(values, name)
            if t == "f8":
                flat.append(_finite(value, name))
            elif t == "i8":
                if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                    raise CodecError(name, f"must be an integer, got {value!r}")
                flat.append(int(value))
            elif t == "bool":
                flat.append(bool(value))
            elif t == "f8?":
                flat += [value is not None, 0.0 if value is None else _finite(value, name)]
            else:
                flat += _finite_array(value, name, size).tolist()
        try:
            parts = [self._head, self._struct.pack(*flat)]
        except struct.error as error:  # an int64 out of range
            raise CodecError(self.kind, f"cannot be packed: {error}") from None
        for name, t in self._strings:
            value = _get(values, name)
            if t == "str":
                parts.append(_pack_string(value, name))
            else:
                items = list(value)
                parts.append(_U16.pack(_u16(len(items), name)))
                parts += [_pack_string(item, f"{name}[{i}]") for i, item in enumerate(items)]
        return b"".join(parts)

    # -- decode ----------------------------------------------------------------------------------------
    def decode(self, data: bytes | bytearray | memoryview) -> dict[str, Any]:
        buffer = memoryview(data)
        if buffer[:len(self._head)] != self._head:
            self._refuse_head(buffer)
        offset = len(self._head)
        if len(buffer) < offset + self._struct.size:
            raise CodecError("payload", f"{len(buffer)} bytes is shorter than a {self.kind!r} message's "
                                        f"{offset + self._struct.size} bytes of numbers")
        flat = self._struct.unpack_from(buffer, offset)
        offset += self._struct.size
        out: dict[str, Any] = {}
        i = 0
        for name, t, size in self._numbers:
            if size is not None:
                out[name] = _finite_array(flat[i:i + size], name, size)
                i += size
            elif t == "f8?":
                out[name] = _finite(flat[i + 1], name) if flat[i] else None
                i += 2
            else:
                out[name] = _finite(flat[i], name) if t == "f8" else flat[i]
                i += 1
        for name, t in self._strings:
            if t == "str":
                out[name], offset = _unpack_string(buffer, offset, name)
            else:
                count, offset = _unpack_u16(buffer, offset, name)
                items = []
                for k in range(count):
                    item, offset = _unpack_string(buffer, offset, f"{name}[{k}]")
                    items.append(item)
                out[name] = tuple(items)
        if offset != len(buffer):
            raise CodecError("payload", f"{len(buffer) - offset} bytes follow the end of a {self.kind!r} message")
        return out

    def _refuse_head(self, buffer: memoryview) -> None:
        if len(buffer) < _PREAMBLE.size:
            raise CodecError("payload", f"{len(buffer)} bytes is shorter than the {_PREAMBLE.size}-byte preamble")
        magic, version, kind_len = _PREAMBLE.unpack_from(buffer)
        if magic != MAGIC:
            raise CodecError("payload", f"does not start with {MAGIC!r} (got {bytes(magic)!r}): not a packed "
                                        "BiAssemble message")
        if version != SCHEMA_VERSION:
            raise CodecError("version", f"packed schema version {version} is not supported (this side speaks "
                                        f"{SCHEMA_VERSION})")
        kind = bytes(buffer[_PREAMBLE.size:_PREAMBLE.size + kind_len]).decode(errors="replace")
        raise CodecError("kind", f"expected a {self.kind!r} message, got {kind!r}")


def _get(values: dict[str, Any], name: str) -> Any:
    try:
        return values[name]
    except KeyError:
        raise CodecError(name, "missing") from None


def _finite(value: Any, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise CodecError(name, f"must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise CodecError(name, f"scalar {value} is not finite")
    return value


def _finite_array(value: Any, name: str, size: int) -> np.ndarray:
    """`value` as a (size,) float64 array of finite values."""
    array = np.asarray(value, dtype=float)
    if array.shape != (size,):
        raise CodecError(name, f"shape {array.shape} is wrong; expected ({size},)")
    values = array.tolist()  # math.isfinite over a list: ~0.5 us for 7 values, against ~4 us for np.isfinite
    if not all(map(math.isfinite, values)):
        raise CodecError(name, f"contains {sum(not math.isfinite(v) for v in values)} non-finite values")
    return array


def _u16(n: int, name: str) -> int:
    if n > 0xFFFF:
        raise CodecError(name, f"{n} is over the limit of 65535 (bytes or items)")
    return n


def _pack_string(value: Any, name: str) -> bytes:
    if not isinstance(value, str):
        raise CodecError(name, f"must be a string, got {value!r}")
    data = value.encode()
    return _U16.pack(_u16(len(data), name)) + data


def _unpack_u16(buffer: memoryview, offset: int, name: str) -> tuple[int, int]:
    if offset + 2 > len(buffer):
        raise CodecError(name, "the payload ends before its length")
    return _U16.unpack_from(buffer, offset)[0], offset + 2


def _unpack_string(buffer: memoryview, offset: int, name: str) -> tuple[str, int]:
    n, offset = _unpack_u16(buffer, offset, name)
    if offset + n > len(buffer):
        raise CodecError(name, f"its {n} bytes run past the end of the {len(buffer)}-byte payload")
    try:
        return bytes(buffer[offset:offset + n]).decode(), offset + n
    except UnicodeDecodeError:
        raise CodecError(name, "is not valid UTF-8") from None
