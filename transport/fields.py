"""Readers for the fields of a decoded record: each checks what the message needs (presence, type,
dtype, shape, finite values) and names the bad field in its CodecError. `path` is the dotted path of
the record within the message ("" at the top)."""
from __future__ import annotations

from typing import Any

import numpy as np

from transport.codec import CodecError


def field_path(path: str, key: str) -> str:
    """The dotted path of `key` in the record at `path`."""
    return f"{path}.{key}" if path else key


def value(body: Any, key: str, path: str) -> Any:
    if not isinstance(body, dict):
        raise CodecError(path, f"must be a record, got {type(body).__name__}")
    if key not in body:
        raise CodecError(field_path(path, key), "missing")
    return body[key]


def array(body: Any, key: str, path: str, *, kind: str, shape: tuple[int | None, ...],
          allow_empty: bool = False, allow_inf: bool = False, max_rows: int | None = None) -> np.ndarray:
    """`kind` is a numpy dtype kind set ('f' float, 'iu' integer, 'u' unsigned); None in `shape` = any;
    `max_rows` bounds the first dimension (checked before the values are scanned)."""
    where = field_path(path, key)
    found = value(body, key, path)
    if not isinstance(found, np.ndarray):
        raise CodecError(where, f"must be an array, got {type(found).__name__}")
    if found.dtype.kind not in kind:
        raise CodecError(where, f"dtype {found.dtype} is wrong; expected kind {kind!r}")
    if found.ndim != len(shape) or any(want is not None and got != want for got, want in zip(found.shape, shape)):
        pretty = tuple("N" if n is None else n for n in shape)
        raise CodecError(where, f"shape {found.shape} is wrong; expected {pretty}")
    if max_rows is not None and found.ndim and found.shape[0] > max_rows:
        raise CodecError(where, f"has {found.shape[0]} rows; at most {max_rows} are accepted")
    if found.size == 0 and not allow_empty:
        raise CodecError(where, "is empty")
    if found.dtype.kind == "f":
        if np.isnan(found).any():
            raise CodecError(where, f"contains {int(np.isnan(found).sum())} NaN values")
        if not allow_inf and np.isinf(found).any():
            raise CodecError(where, f"contains {int(np.isinf(found).sum())} infinite values")
    return found


def number(body: Any, key: str, path: str) -> float:
    found = value(body, key, path)
    if isinstance(found, bool) or not isinstance(found, (int, float)):
        raise CodecError(field_path(path, key), f"must be a number, got {found!r}")
    return float(found)


def integer(body: Any, key: str, path: str, *, low: int, high: int) -> int:
    """An integer in [low, high]; an integral float (640.0, as some JSON writers send it) counts."""
    found = value(body, key, path)
    integral = isinstance(found, int) or (isinstance(found, float) and found.is_integer())
    if isinstance(found, bool) or not integral or not low <= found <= high:
        raise CodecError(field_path(path, key), f"must be an integer in [{low}, {high}], got {found!r}")
    return int(found)


def unit_rows(found: np.ndarray, where: str, tolerance: float) -> np.ndarray:
    """`found` ((N, 3) floats) when every row has length 1 within `tolerance`."""
    off = np.abs(np.linalg.norm(found.astype(np.float64), axis=1) - 1.0) > tolerance
    if off.any():
        first = int(np.argmax(off))
        raise CodecError(where, f"{int(off.sum())} rows are not unit vectors (|norm - 1| > {tolerance:g}; "
                                f"row {first} has norm {np.linalg.norm(found[first]):.4g})")
    return found


def string(body: Any, key: str, path: str) -> str:
    found = value(body, key, path)
    if not isinstance(found, str) or not found:
        raise CodecError(field_path(path, key), f"must be a non-empty string, got {found!r}")
    return found


def record(body: Any, key: str, path: str) -> dict[str, Any]:
    found = value(body, key, path)
    if not isinstance(found, dict):
        raise CodecError(field_path(path, key), f"must be a record, got {type(found).__name__}")
    return found


def pose(body: Any, key: str, path: str) -> np.ndarray:
    """A 4x4 rigid transform (a rotation, not a reflection)."""
    found = array(body, key, path, kind="f", shape=(4, 4)).astype(np.float64)
    rotation = found[:3, :3]
    orthonormal = np.allclose(rotation.T @ rotation, np.eye(3), atol=1e-4) and np.linalg.det(rotation) > 0
    if not np.allclose(found[3], [0, 0, 0, 1], atol=1e-9) or not orthonormal:
        raise CodecError(field_path(path, key), "is not a rigid transform (rotation not orthonormal with "
                                                "determinant 1, or last row not 0 0 0 1)")
    return found
