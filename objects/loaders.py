"""Real meshes in: any file trimesh reads (OBJ, STL, PLY, GLB, OFF; OBJ read by us, `objects.obj_text`),
whole (we fracture it) or already broken into piece files, and the Breaking Bad layout
`<root>/<category>/<shape>/fractured_<k>/piece_<i>.obj`.

A file is checked as read (`objects.mesh_read`), then repaired into one watertight solid (`objects.repair`:
holes closed, touching or overlapping solids merged, parts rebuilt), and each load says what that took in
a `RepairReport`. Piece files must also fit together (`objects.piece_contact`). Sizes are checked after
`scale` (or the scale that makes the object `size_m` across).
"""
from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import dataclass, replace
from pathlib import Path

import manifold3d as mf
import numpy as np
import trimesh

from objects.errors import ObjectError
from objects.fracture import Fragment
from objects.geometry import from_trimesh
from objects.mesh_read import MESH_SUFFIXES, existing_file, read_mesh
from objects.piece_contact import SEAM_TOLERANCE, check_fit
from objects.repair import RepairReport, repair
from objects.shapes import centred
from objects.spec import MAX_EXTENT_M, MIN_EXTENT_M

LOADER_VERSION = 2


def load_mesh(path: Path, what: str = "mesh file") -> tuple[trimesh.Trimesh, RepairReport]:
    """Read one mesh file (scenes are flattened into one mesh) and repair it into one solid, or raise ObjectError."""
    path = existing_file(path, what)
    vertices, faces = read_mesh(path, what)
    mesh, report = repair(vertices, faces, f"{what} {path}")
    return mesh, replace(report, file=str(path))


def to_solid(mesh: trimesh.Trimesh, path: Path) -> mf.Manifold:
    try:
        return from_trimesh(mesh)
    except ValueError as error:
        raise ObjectError(f"mesh file {path}: {error}") from error


def sized(extent: float, scale: float, size_m: float | None, where: str) -> float:
    """The scale to apply: `scale`, or the one that makes the longest side `size_m`; the size checked."""
    if size_m is not None:
        scale = size_m / extent
    if not MIN_EXTENT_M <= extent * scale <= MAX_EXTENT_M:
        raise ObjectError(
            f"{where}: the object is {extent * scale:.4g} m across after scale {scale:g}; expected "
            f"{MIN_EXTENT_M}-{MAX_EXTENT_M} m (meshes are read as metres: set `scale`, e.g. 0.001 for millimetres, "
            "or `size_m`)"
        )
    return scale


def load_whole_solid(path: Path, scale: float = 1.0, size_m: float | None = None) -> tuple[mf.Manifold, RepairReport]:
    """A whole object from a mesh file, repaired and scaled, in its object frame (centroid at the origin, axes
    as in the file), and what the repair took."""
    path = existing_file(path, "object file")
    mesh, report = load_mesh(path, "object file")
    scale = sized(float(mesh.extents.max()), scale, size_m, f"object file {path}")
    mesh.apply_scale(scale)
    return centred(to_solid(mesh, path)).as_original(), replace(report, scale=scale)


def mark_seams(meshes: list[trimesh.Trimesh], tolerance: float) -> list[np.ndarray]:
    """Per mesh, the faces whose centroid lies within `tolerance` of another piece's surface."""
    masks = []
    for i, mesh in enumerate(meshes):
        mask = np.zeros(len(mesh.faces), dtype=bool)
        centroids = mesh.triangles_center
        for j, other in enumerate(meshes):
            if i == j:
                continue
            lo, hi = other.bounds[0] - tolerance, other.bounds[1] + tolerance
            near = np.flatnonzero(np.all((centroids >= lo) & (centroids <= hi), axis=1) & ~mask)
            if len(near):
                _, distance, _ = trimesh.proximity.closest_point(other, centroids[near])
                mask[near[distance <= tolerance]] = True
        masks.append(mask)
    return masks


def load_pieces(paths: list[Path], poses: list[np.ndarray] | None, scale: float = 1.0,
                size_m: float | None = None) -> tuple[list[trimesh.Trimesh], list[RepairReport]]:
    """Already-broken pieces, each repaired, moved into their assembled frame by `poses` (or taken as
    assembled) and scaled; checked to fit together (`objects.piece_contact`)."""
    meshes, reports = [], []
    for index, path in enumerate(paths):
        mesh, report = load_mesh(path, "piece file")
        if poses is not None:
            pose = np.asarray(poses[index], dtype=float)
            if pose.shape != (4, 4) or not np.allclose(pose[:3, :3] @ pose[:3, :3].T, np.eye(3), atol=1e-6):
                raise ObjectError(f"piece_poses[{index}] (for {path}) is not a rigid 4x4 transform")
            mesh.apply_transform(pose)
        meshes.append(mesh)
        reports.append(report)
    extent = float(np.ptp(np.vstack([m.vertices for m in meshes]), axis=0).max())
    scale = sized(extent, scale, size_m, f"piece files {paths[0]}, ...")
    for mesh in meshes:
        mesh.apply_scale(scale)
    check_fit([to_solid(m, p) for m, p in zip(meshes, paths)], [str(Path(p).resolve()) for p in paths],
              _diagonal(meshes))
    return meshes, [replace(r, scale=scale) for r in reports]


def load_piece_fragments(paths: list[Path], poses: list[np.ndarray] | None, scale: float = 1.0,
                         size_m: float | None = None) -> tuple[list[Fragment], list[RepairReport]]:
    """`load_pieces`, re-centred on the whole object's centroid, with seams found by proximity."""
    meshes, reports = load_pieces(paths, poses, scale, size_m)
    volumes = np.array([m.volume for m in meshes])
    centroid = (volumes[:, None] * np.array([m.center_mass for m in meshes])).sum(0) / volumes.sum()
    for mesh in meshes:
        mesh.apply_translation(-centroid)
    seams = mark_seams(meshes, tolerance=SEAM_TOLERANCE * _diagonal(meshes))
    fragments = [Fragment(np.asarray(m.vertices, float), np.asarray(m.faces, np.int64), s, float(m.volume))
                 for m, s in zip(meshes, seams)]
    return fragments, reports


def _diagonal(meshes: list[trimesh.Trimesh]) -> float:
    return float(np.linalg.norm(np.ptp(np.vstack([m.vertices for m in meshes]), axis=0)))


@dataclass(frozen=True)
class BreakingBadFracture:
    category: str
    shape: str
    fracture: int  # k of fractured_<k>
    piece_files: tuple[Path, ...]  # sorted by piece index


_FRACTURE_DIR = re.compile(r"^fractured_(\d+)$")
_PIECE_FILE = re.compile(r"^piece_(\d+)\.obj$")


def breaking_bad_location(piece_file: Path) -> tuple[str, str, int] | None:
    """(category, shape, k) when `piece_file` sits at `<category>/<shape>/fractured_<k>/piece_<i>.obj`."""
    path = Path(piece_file)
    match = _FRACTURE_DIR.match(path.parent.name)
    if not _PIECE_FILE.match(path.name) or match is None or len(path.parents) < 3:
        return None
    return path.parents[2].name, path.parents[1].name, int(match.group(1))


def breaking_bad_fractures(root: Path, categories: tuple[str, ...] | None = None) -> Iterator[BreakingBadFracture]:
    """Walk a decompressed Breaking Bad tree: `<root>/<category>/<shape>/fractured_<k>/piece_<i>.obj`."""
    root = Path(root)
    if not root.is_dir():
        raise ObjectError(f"Breaking Bad root {root} is not a directory")
    for category_dir in sorted(p for p in root.iterdir() if p.is_dir()):
        if categories is not None and category_dir.name not in categories:
            continue
        for shape_dir in sorted(p for p in category_dir.iterdir() if p.is_dir()):
            for fracture_dir in sorted(p for p in shape_dir.iterdir() if p.is_dir() and _FRACTURE_DIR.match(p.name)):
                pieces = sorted(
                    (int(m.group(1)), p) for p in fracture_dir.iterdir() if (m := _PIECE_FILE.match(p.name))
                )
                if len(pieces) < 2:
                    raise ObjectError(f"Breaking Bad fracture {fracture_dir} has {len(pieces)} piece_<i>.obj files; need at least 2")
                yield BreakingBadFracture(
                    category_dir.name, shape_dir.name, int(_FRACTURE_DIR.match(fracture_dir.name).group(1)),
                    tuple(p for _, p in pieces),
                )


def piece_files_in(folder: Path) -> list[Path]:
    """A folder's piece files: Breaking Bad's `piece_<i>.obj` in index order, else its mesh files by name."""
    folder = Path(folder).expanduser().resolve()
    numbered = sorted((int(m.group(1)), p) for p in folder.iterdir() if (m := _PIECE_FILE.match(p.name)))
    files = [p for _, p in numbered] or sorted(
        p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in MESH_SUFFIXES)
    if len(files) < 2:
        raise ObjectError(f"folder {folder} has {len(files)} mesh files; piece files need at least 2")
    return files
