"""A mesh file in, as checked raw arrays: every way a file can be unusable as written (missing, empty, not a
mesh, truncated, NaN/inf coordinates, faces out of range or degenerate) is one `ObjectError` naming the file,
with the line for OBJ. Repair (holes, several solids) comes after, in `objects.repair`."""
from __future__ import annotations

import io
import struct
from pathlib import Path

import numpy as np
import trimesh

from objects.errors import ObjectError
from objects.obj_text import parse_obj

MESH_SUFFIXES = (".obj", ".stl", ".ply", ".glb", ".gltf", ".off")
_TO_ASCII = bytes(range(128)) + b"?" * 128  # bytes.translate table: every non-ASCII byte becomes '?'


def existing_file(path: Path, what: str) -> Path:
    path = Path(path).expanduser()
    if not path.exists():
        raise ObjectError(f"{what} {path} does not exist")
    if not path.is_file():
        raise ObjectError(f"{what} {path} is not a file")
    if path.stat().st_size == 0:
        raise ObjectError(f"{what} {path} is empty (0 bytes)")
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise ObjectError(f"{what} {path}: unsupported mesh format {path.suffix!r}; expected one of "
                          f"{', '.join(MESH_SUFFIXES)}")
    return path.resolve()


def read_mesh(path: Path, what: str) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (n, 3) float64, triangles (m, 3) int64) as the file has them, checked; or ObjectError."""
    path = existing_file(path, what)
    where, suffix = f"{what} {path}", path.suffix.lower()
    try:
        data = path.read_bytes()
    except OSError as error:
        raise ObjectError(f"{where} cannot be read: {error.strerror}") from error
    if suffix == ".obj":
        vertices, faces = parse_obj(data, where)
    else:
        if suffix == ".stl":
            _check_stl_length(data, where)
        vertices, faces = _read_with_trimesh(path, _ascii_text(data, suffix), suffix, where)
        _check_arrays(vertices, faces, where, "triangle" if suffix == ".stl" else "vertex")
    if len(faces) == 0:
        raise ObjectError(f"{where} contains no triangles")
    return vertices, faces


def _check_stl_length(data: bytes, where: str) -> None:
    """A binary STL's length is fixed by the triangle count in its header (trimesh reads a cut-off one as empty)."""
    if data[:5].lower() == b"solid" and b"facet" in data[:4096]:
        return  # ASCII STL
    if len(data) < 84:
        raise ObjectError(f"{where}: not an STL file ({len(data)} bytes, shorter than a binary STL's header)")
    count = struct.unpack_from("<I", data, 80)[0]
    if len(data) != 84 + 50 * count:
        raise ObjectError(f"{where}: binary STL header says {count} triangles ({84 + 50 * count} bytes) but the file "
                          f"has {len(data)} bytes: truncated, or not an STL file")


def _ascii_text(data: bytes, suffix: str) -> bytes:
    """The file with every non-ASCII byte of its text (an ASCII STL, OFF, a PLY's header) made '?', byte for byte:
    only names and comments hold such bytes, and trimesh fails on a latin-1 one (or wants charset_normalizer)."""
    if suffix == ".ply" and (end := data.find(b"end_header")) > 0:
        return data[:end].translate(_TO_ASCII) + data[end:]
    if suffix == ".off" or (suffix == ".stl" and data[:5].lower() == b"solid" and b"facet" in data[:4096]):
        return data.translate(_TO_ASCII)
    return data


def _read_with_trimesh(path: Path, data: bytes, suffix: str, where: str) -> tuple[np.ndarray, np.ndarray]:
    """`data` is read from memory; a glTF from its path, for the buffers it names beside it."""
    source = path if suffix in (".gltf", ".glb") else io.BytesIO(data)
    try:
        with np.errstate(all="ignore"):  # normals of NaN/inf vertices, which _check_arrays then names
            mesh = trimesh.load(source, file_type=suffix[1:], force="mesh", process=False)
    except Exception as error:  # trimesh raises many types for malformed files
        raise ObjectError(f"{where} cannot be read as {suffix[1:].upper()}: {error}") from error
    if not isinstance(mesh, trimesh.Trimesh):
        raise ObjectError(f"{where} contains no triangles")
    return np.asarray(mesh.vertices, dtype=float).reshape(-1, 3), np.asarray(mesh.faces).reshape(-1, 3)


def _check_arrays(vertices: np.ndarray, faces: np.ndarray, where: str, unit: str) -> None:
    """What trimesh hands back unchecked: NaN/inf positions, face indices out of range or repeated. `unit`: STL
    stores 3 vertices per triangle, so a bad vertex is named by its triangle."""
    bad = np.flatnonzero(~np.isfinite(vertices).all(axis=1))
    if len(bad):
        number = bad[0] // 3 + 1 if unit == "triangle" else bad[0] + 1
        kind = "a NaN" if np.isnan(vertices[bad[0]]).any() else "an infinite"
        raise ObjectError(f"{where}: {unit} {number} has {kind} coordinate")
    if len(faces) == 0:
        return
    out = np.flatnonzero(((faces < 0) | (faces >= len(vertices))).any(axis=1))
    if len(out):
        index = next(int(i) for i in faces[out[0]] if not 0 <= i < len(vertices))
        raise ObjectError(f"{where}: face {out[0] + 1} refers to vertex {index + 1}, but the file has "
                          f"{len(vertices)} vertices")
    a, b, c = faces.T
    repeated = np.flatnonzero((a == b) | (b == c) | (a == c))
    if len(repeated):
        face = faces[repeated[0]]
        twice = face[0] if face[0] in face[1:] else face[1]
        raise ObjectError(f"{where}: face {repeated[0] + 1} uses vertex {int(twice) + 1} twice (a degenerate face)")
