"""Real meshes in: any file trimesh reads (OBJ, STL, PLY, GLB, OFF), whole (we fracture it) or
already broken into piece files, and the Breaking Bad layout
`<root>/<category>/<shape>/fractured_<k>/piece_<i>.obj`.

Repair is limited to what is safe: merging duplicate vertices, dropping degenerate and duplicate
faces, making the winding consistent and outward, and closing small holes. A mesh that is still not
watertight, has no volume, or falls apart into several solids is rejected with an error naming the
file and the reason.
"""
from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import manifold3d as mf
import numpy as np
import trimesh

from objects.errors import ObjectError
from objects.fracture import Fragment
from objects.geometry import from_trimesh
from objects.shapes import centred

LOADER_VERSION = 1
# A graspable household object, after `scale`: anything outside is almost surely in other units.
MIN_EXTENT_M, MAX_EXTENT_M = 0.02, 1.0
MESH_SUFFIXES = (".obj", ".stl", ".ply", ".glb", ".gltf", ".off")


def existing_file(path: Path, what: str) -> Path:
    path = Path(path).expanduser()
    if not path.exists():
        raise ObjectError(f"{what} {path} does not exist")
    if not path.is_file():
        raise ObjectError(f"{what} {path} is not a file")
    if path.stat().st_size == 0:
        raise ObjectError(f"{what} {path} is empty (0 bytes)")
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise ObjectError(f"{what} {path}: unsupported mesh format {path.suffix!r}; expected one of {', '.join(MESH_SUFFIXES)}")
    return path.resolve()


def load_mesh(path: Path) -> trimesh.Trimesh:
    """Read one mesh file (scenes are flattened into one mesh) and repair it, or raise ObjectError."""
    path = existing_file(path, "mesh file")
    try:
        mesh = trimesh.load(path, force="mesh", process=False)
    except Exception as error:  # trimesh raises many types for malformed files
        raise ObjectError(f"mesh file {path} could not be read: {error}") from error
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0 or len(mesh.vertices) < 4:
        raise ObjectError(f"mesh file {path} contains no triangles")
    return repair(mesh, path)


def repair(mesh: trimesh.Trimesh, path: Path) -> trimesh.Trimesh:
    mesh = trimesh.Trimesh(np.asarray(mesh.vertices, float), np.asarray(mesh.faces), process=True, validate=True)
    mesh.remove_unreferenced_vertices()
    if len(mesh.faces) == 0:
        raise ObjectError(f"mesh file {path}: all faces are degenerate")
    if not mesh.is_watertight:
        trimesh.repair.fill_holes(mesh)
    if not mesh.is_watertight:
        open_edges = len(trimesh.grouping.group_rows(mesh.edges_sorted, require_count=1))
        raise ObjectError(f"mesh file {path} is not watertight and could not be repaired ({open_edges} open edges)")
    trimesh.repair.fix_normals(mesh)
    if mesh.volume <= 0 or not np.isfinite(mesh.volume):
        raise ObjectError(f"mesh file {path} encloses no volume (volume {mesh.volume:.3g})")
    return mesh


def to_solid(mesh: trimesh.Trimesh, path: Path) -> mf.Manifold:
    try:
        solid = from_trimesh(mesh)
    except ValueError as error:
        raise ObjectError(f"mesh file {path}: {error}") from error
    parts = solid.decompose()
    if len(parts) != 1:
        raise ObjectError(f"mesh file {path} consists of {len(parts)} separate solids; expected one object")
    return solid


def check_size(extent: float, scale: float, where: str) -> None:
    if not MIN_EXTENT_M <= extent <= MAX_EXTENT_M:
        raise ObjectError(
            f"{where}: the object is {extent:.4g} m across after scale {scale:g}; expected {MIN_EXTENT_M}-{MAX_EXTENT_M} m "
            f"(meshes are read as metres: set `scale`, e.g. 0.001 for millimetres)"
        )


def load_whole_solid(path: Path, scale: float = 1.0) -> mf.Manifold:
    """A whole object from a mesh file, scaled, in its object frame (centroid at the origin, axes as
    in the file)."""
    path = existing_file(path, "object file")
    mesh = load_mesh(path)
    mesh.apply_scale(scale)
    check_size(float(mesh.extents.max()), scale, f"object file {path}")
    return centred(to_solid(mesh, path)).as_original()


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


def load_piece_fragments(paths: list[Path], poses: list[np.ndarray] | None, scale: float = 1.0) -> list[Fragment]:
    """Already-broken pieces, moved into their assembled frame by `poses` (or taken as assembled),
    scaled, and re-centred on the whole object's centroid; seams found by proximity."""
    meshes = []
    for index, path in enumerate(paths):
        mesh = load_mesh(path)
        if poses is not None:
            pose = np.asarray(poses[index], dtype=float)
            if pose.shape != (4, 4) or not np.allclose(pose[:3, :3] @ pose[:3, :3].T, np.eye(3), atol=1e-6):
                raise ObjectError(f"piece_poses[{index}] (for {path}) is not a rigid 4x4 transform")
            mesh.apply_transform(pose)
        to_solid(mesh, path)  # rejects pieces that are not one valid solid
        meshes.append(mesh)
    for mesh in meshes:
        mesh.apply_scale(scale)
    check_size(float(np.ptp(np.vstack([m.vertices for m in meshes]), axis=0).max()), scale, f"piece files {paths[0]}, ...")
    volumes = np.array([m.volume for m in meshes])
    centroid = (volumes[:, None] * np.array([m.center_mass for m in meshes])).sum(0) / volumes.sum()
    for mesh in meshes:
        mesh.apply_translation(-centroid)
    diagonal = float(np.linalg.norm(np.ptp(np.vstack([m.vertices for m in meshes]), axis=0)))
    seams = mark_seams(meshes, tolerance=2e-3 * diagonal)
    return [Fragment(np.asarray(m.vertices, float), np.asarray(m.faces, np.int64), s, float(m.volume))
            for m, s in zip(meshes, seams)]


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
