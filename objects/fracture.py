"""Break a solid into pieces along rough, irregular seams.

Each cut is a boolean with a "blade": a thick slab whose top face is a noisy heightfield (a sum of
random Fourier modes, big and small) over a plane of random orientation through (near) the centroid
of the piece being cut. The piece intersected with the blade and the piece minus the blade share
exactly the same seam surface, so volumes add up to the whole (to float precision), and every
triangle that came from a blade is a seam face (manifold3d keeps each triangle's original mesh id).
More than two pieces: the largest piece is cut again, until there are N. A cut is rejected (and
another blade drawn) when a side is not one connected solid or is smaller than the sliver limit.
"""
from __future__ import annotations

from dataclasses import dataclass

import manifold3d as mf
import numpy as np
import trimesh
from scipy.spatial import cKDTree

from objects.errors import ObjectError

FRACTURE_VERSION = 2  # bump when the algorithm or its defaults change: part of every cache key


@dataclass(frozen=True)
class FractureSettings:
    roughness: tuple[float, float] = (0.02, 0.04)  # seam amplitude, as a fraction of the object's size
    grid: int = 56  # heightfield resolution of a blade
    min_piece_fraction: float = 0.3  # each piece >= this / N of the whole volume
    attempts_per_cut: int = 40


@dataclass(frozen=True)
class Fragment:
    vertices: np.ndarray  # (n, 3) float64, object frame
    faces: np.ndarray  # (m, 3) int64
    seam: np.ndarray  # (m,) bool: the face lies on a fracture surface
    volume: float
    # Convex collision parts made with the geometry (e.g. the cap's exact sleeve); None: run coacd.
    convex_parts: tuple[trimesh.Trimesh, ...] | None = None


def _orthonormal_frame(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    helper = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(normal, helper)
    u /= np.linalg.norm(u)
    return u, np.cross(normal, u)


def _noise(rng: np.random.Generator, size: float, roughness: float, uu: np.ndarray, vv: np.ndarray) -> np.ndarray:
    """A random smooth-but-irregular heightfield: a few long waves plus a rougher short-wave octave."""
    height = np.zeros_like(uu)
    for wavelength, amplitude, count in ((0.5, 1.0, 3), (0.2, 0.5, 4), (0.08, 0.25, 6)):
        for _ in range(count):
            angle = rng.uniform(0, 2 * np.pi)
            k = 2 * np.pi / (wavelength * size * rng.uniform(0.7, 1.3))
            phase = rng.uniform(0, 2 * np.pi)
            height += amplitude / np.sqrt(count) * np.sin(k * (np.cos(angle) * uu + np.sin(angle) * vv) + phase)
    return roughness * size * height


def make_blade(rng: np.random.Generator, center: np.ndarray, normal: np.ndarray, size: float,
               roughness: float, grid: int) -> mf.Manifold:
    """The solid below a noisy surface {center + u*e_u + v*e_v + (h(u,v)) * normal}, `size` across."""
    e_u, e_v = _orthonormal_frame(normal)
    half = 1.5 * size
    ticks = np.linspace(-half, half, grid)
    uu, vv = np.meshgrid(ticks, ticks, indexing="ij")
    height = _noise(rng, size, roughness, uu, vv)
    depth = 3.0 * size
    top = center + uu[..., None] * e_u + vv[..., None] * e_v + height[..., None] * normal
    bottom = center + uu[..., None] * e_u + vv[..., None] * e_v - depth * normal
    n = grid * grid
    vertices = np.concatenate([top.reshape(-1, 3), bottom.reshape(-1, 3)])
    idx = np.arange(n).reshape(grid, grid)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    top_faces = np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    bottom_faces = top_faces[:, ::-1] + n
    ring = np.concatenate([idx[:, 0], idx[-1, 1:], idx[-2::-1, -1], idx[0, -2:0:-1]])
    ring_next = np.roll(ring, -1)
    walls = np.concatenate([
        np.column_stack([ring, ring + n, ring_next + n]),
        np.column_stack([ring, ring_next + n, ring_next]),
    ])
    faces = np.concatenate([top_faces, bottom_faces, walls]).astype(np.uint64)
    blade = mf.Manifold(mf.Mesh64(np.ascontiguousarray(vertices), np.ascontiguousarray(faces)))
    if blade.status() != mf.Error.NoError or blade.volume() <= 0:
        raise ObjectError(f"internal error: fracture blade is not a valid solid ({blade.status()})")
    return blade.as_original()


def _extent(solid: mf.Manifold) -> float:
    lo, hi = np.split(np.asarray(solid.bounding_box()), 2)
    return float(np.linalg.norm(hi - lo))


def _centroid(solid: mf.Manifold) -> np.ndarray:
    mesh = solid.to_mesh64()
    v = np.asarray(mesh.vert_properties)[:, :3]
    f = np.asarray(mesh.tri_verts)
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    vol6 = np.einsum("ij,ij->i", a, np.cross(b, c))
    return (vol6[:, None] * (a + b + c)).sum(0) / (4.0 * vol6.sum())


def _try_cut(rng: np.random.Generator, solid: mf.Manifold, size: float, min_volume: float,
             settings: FractureSettings) -> tuple[mf.Manifold, mf.Manifold, int] | None:
    normal = rng.normal(size=3)
    normal /= np.linalg.norm(normal)
    center = _centroid(solid) + normal * rng.uniform(-0.12, 0.12) * _extent(solid)
    blade = make_blade(rng, center, normal, size, rng.uniform(*settings.roughness), settings.grid)
    inside, outside = solid ^ blade, solid - blade
    for part in (inside, outside):
        if part.is_empty() or part.volume() < min_volume or len(part.decompose()) != 1:
            return None
    return inside, outside, blade.original_id()


def fracture(solid: mf.Manifold, pieces: int, rng: np.random.Generator,
             settings: FractureSettings = FractureSettings()) -> list[Fragment]:
    """Cut `solid` into `pieces` connected watertight fragments with rough seams."""
    if not 2 <= pieces <= 8:
        raise ObjectError(f"pieces must be in [2, 8], got {pieces}")
    total = solid.volume()
    size = _extent(solid)
    min_volume = settings.min_piece_fraction / pieces * total
    parts = [solid]
    blade_ids: set[int] = set()
    while len(parts) < pieces:
        for index in np.argsort([-p.volume() for p in parts]):
            cut = None
            for _ in range(settings.attempts_per_cut):
                cut = _try_cut(rng, parts[index], size, min_volume, settings)
                if cut is not None:
                    break
            if cut is not None:
                parts[index:index + 1] = cut[:2]
                blade_ids.add(cut[2])
                break
        else:
            raise ObjectError(
                f"fracture failed: no cut into {pieces} connected pieces of >= {settings.min_piece_fraction / pieces:.3f} "
                f"of the volume after {settings.attempts_per_cut} attempts per piece"
            )
    fragments = [_fragment(p, blade_ids) for p in parts]
    error = abs(sum(f.volume for f in fragments) - total) / total
    if error > 1e-6:
        raise ObjectError(f"fracture failed: piece volumes differ from the whole by {error:.2e} (relative)")
    return fragments


def _fragment(solid: mf.Manifold, blade_ids: set[int]) -> Fragment:
    mesh = solid.to_mesh64()
    faces = np.asarray(mesh.tri_verts).astype(np.int64)
    run_index = np.asarray(mesh.run_index) // 3
    run_ids = np.asarray(mesh.run_original_id)
    seam = np.zeros(len(faces), dtype=bool)
    for start, stop, original in zip(run_index[:-1], run_index[1:], run_ids):
        if int(original) in blade_ids:
            seam[start:stop] = True
    return Fragment(np.asarray(mesh.vert_properties)[:, :3].copy(), faces, seam, float(solid.volume()))


def seam_neighbours(fragments: list[Fragment], tolerance: float = 1e-7) -> list[tuple[int, int]]:
    """Pairs of fragments that share seam surface (some seam vertex of one lies on the other's seam)."""
    trees = []
    for f in fragments:
        seam_vertices = np.unique(f.faces[f.seam].ravel())
        trees.append(cKDTree(f.vertices[seam_vertices]) if len(seam_vertices) else None)
    pairs = []
    for i in range(len(fragments)):
        for j in range(i + 1, len(fragments)):
            if trees[i] is None or trees[j] is None:
                continue
            counts = trees[i].query_ball_tree(trees[j], r=tolerance)
            if sum(len(c) for c in counts) >= 3:
                pairs.append((i, j))
    return pairs
