"""Wavefront OBJ read by us, not by trimesh: trimesh drops a vertex with a NaN and fills the hole, gives numpy's
words for a face index out of range or a cut-off last line, and needs charset_normalizer for a latin-1 comment.
Here every problem is one message naming the line; only positions (`v`) and faces (`f`) are kept, polygons as
triangle fans."""
from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from objects.errors import ObjectError

# Statements of the OBJ format that carry nothing we use (texture, normals, groups, materials, free-form).
_IGNORED = frozenset(
    "vt vn vp l p o g s mg usemtl mtllib maplib usemap lod bevel c_interp d_interp trace_obj shadow_obj ctech "
    "stech cstype deg bmat step curv curv2 surf parm trim hole scrv sp end con call csh".split()
)
_CONTROL = bytes(b for b in range(32) if b not in b"\t\n\v\f\r")


def decode(data: bytes, where: str) -> str:
    """The file's text: UTF-8, else latin-1 (a comment in a legacy encoding is fine); binary data is refused."""
    junk = next((i for i, b in enumerate(data[:1 << 16]) if b in _CONTROL), None)
    if junk is not None:
        raise ObjectError(f"{where}: not a text OBJ file (binary byte 0x{data[junk]:02x} at offset {junk})")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return data.decode("latin-1")


def parse_obj(data: bytes, where: str) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (n, 3) float64, triangles (m, 3) int64, 0-based) of an OBJ file's bytes, or ObjectError naming
    the line: a vertex with too few, non-numeric, NaN or infinite coordinates; a face with fewer than 3
    vertices, an index that is 0, not a number or out of range, or a vertex used twice; an unknown statement."""
    lines = decode(data, where).splitlines()
    cut = bool(data) and not data.endswith((b"\n", b"\r"))
    vertices: list[tuple[float, float, float]] = []
    faces: list[tuple[int, int, int]] = []
    face_lines: list[tuple[int, int]] = []  # (line, face) of each triangle: indices are checked at the end
    face_count = 0

    def fail(number: int, message: str) -> ObjectError:
        last = " (the last line, cut off: the file looks truncated)" if cut and number == len(lines) else ""
        return ObjectError(f"{where}: line {number}{last}: {message}")

    for number, line in enumerate(lines, 1):
        words = line.split("#", 1)[0].split()
        if not words or words[0] in _IGNORED:
            continue
        keyword, values = words[0], words[1:]
        if keyword == "v":
            vertices.append(_vertex(values, len(vertices) + 1, lambda m, n=number: fail(n, m)))
        elif keyword == "f":
            face_count += 1
            corners = _corners(values, face_count, len(vertices), lambda m, n=number: fail(n, m))
            faces += [(corners[0], corners[k], corners[k + 1]) for k in range(1, len(corners) - 1)]
            face_lines += [(number, face_count)] * (len(corners) - 2)
        else:
            raise fail(number, f"unknown OBJ statement {keyword[:20]!r}")
    if faces:
        array = np.asarray(faces, dtype=np.int64)
        bad = np.flatnonzero((array >= len(vertices)).any(axis=1))
        if len(bad):
            (number, face), vertex = face_lines[bad[0]], int(array[bad[0]].max()) + 1
            raise fail(number, f"face {face} refers to vertex {vertex}, but the file has {len(vertices)} vertices")
    else:
        array = np.zeros((0, 3), dtype=np.int64)
    return np.asarray(vertices, dtype=float).reshape(-1, 3), array


def _vertex(values: list[str], index: int, fail: Callable[[str], ObjectError]) -> tuple[float, float, float]:
    if len(values) < 3:
        raise fail(f"vertex {index} has {len(values)} coordinate{'s' * (len(values) != 1)}; expected x y z")
    try:
        x, y, z = (float(v) for v in values[:3])
    except ValueError:
        word = next(v for v in values[:3] if not _is_number(v))
        raise fail(f"vertex {index}: {word[:20]!r} is not a number") from None
    for c in (x, y, z):
        if not math.isfinite(c):
            raise fail(f"vertex {index} has {'a NaN' if math.isnan(c) else 'an infinite'} coordinate")
    return x, y, z


def _corners(values: list[str], index: int, defined: int, fail: Callable[[str], ObjectError]) -> list[int]:
    """A face's 0-based vertex indices (`f 1 2 3`, `f 1/1 2/2 3/3`, `f 1//1 ...`; negative ones count back)."""
    if len(values) < 3:
        raise fail(f"face {index} has {len(values)} vertices; a face needs at least 3")
    corners = []
    for value in values:
        text = value.split("/", 1)[0]
        try:
            number = int(text)
        except ValueError:
            raise fail(f"face {index}: {value[:20]!r} is not a vertex index") from None
        if number == 0:
            raise fail(f"face {index} refers to vertex 0; OBJ counts vertices from 1")
        if number < 0:  # relative: -1 is the latest vertex
            if -number > defined:
                raise fail(f"face {index} refers to vertex {number}, but only {defined} vertices precede it")
            number += defined + 1
        corners.append(number - 1)
    if len(set(corners)) != len(corners):
        twice = next(c for c in corners if corners.count(c) > 1)
        raise fail(f"face {index} uses vertex {twice + 1} twice (a degenerate face)")
    return corners


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True
