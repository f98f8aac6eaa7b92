"""Small manifold3d building blocks for the procedural shapes: revolved profiles, hollow vessels,
tubes swept through spheres, and conversion to trimesh."""
from __future__ import annotations

import manifold3d as mf
import numpy as np
import trimesh
from scipy.interpolate import PchipInterpolator
from scipy.spatial import cKDTree

CIRCULAR_SEGMENTS = 36
PROFILE_SAMPLES = 24


def smooth_profile(control: list[tuple[float, float]], n: int = PROFILE_SAMPLES) -> np.ndarray:
    """(z, r) control points, z increasing -> (n, 2) dense (z, r) samples of a monotone-safe spline."""
    pts = np.asarray(control, dtype=float)
    z = np.linspace(pts[0, 0], pts[-1, 0], n)
    r = PchipInterpolator(pts[:, 0], pts[:, 1])(z)
    return np.column_stack([z, np.maximum(r, 1e-4)])


def profile_region(profile: np.ndarray) -> mf.CrossSection:
    """The 2D region |x| <= r(z) (mirrored, so offsets never eat into the axis) in the (x=r, y=z) plane."""
    right = [(r, z) for z, r in profile]
    left = [(-r, z) for z, r in profile[::-1]]
    return mf.CrossSection([np.array(right + left)])


def revolve(region: mf.CrossSection, segments: int = CIRCULAR_SEGMENTS) -> mf.Manifold:
    """Revolve a mirrored (x=r, y=z) region about its y axis, which becomes z."""
    half = region ^ mf.CrossSection.square((10.0, 20.0)).translate((0.0, -10.0))
    return mf.Manifold.revolve(half, segments)


def vessel_regions(
    outer: mf.CrossSection, wall: float, top_z: float, top_radius: float, *, open_top: bool, floor_z: float
) -> tuple[mf.CrossSection, mf.CrossSection]:
    """Outer region and the cavity region: the outer offset inward by `wall`, opened through the top
    (a column of the rim's radius above it) when `open_top`, and never below `floor_z`."""
    shell = outer
    if open_top:
        shell = outer + mf.CrossSection.square((2 * top_radius, 1.0)).translate((-top_radius, top_z - 1e-3))
    cavity = shell.offset(-wall, mf.JoinType.Round, circular_segments=16)
    cavity = cavity ^ mf.CrossSection.square((10.0, 10.0)).translate((-5.0, floor_z))
    return outer, cavity


def tube(points: np.ndarray, radii: np.ndarray, segments: int = 16) -> mf.Manifold:
    """A tube through `points` (k, 3) whose radius varies along it: the union of the convex hulls of
    consecutive spheres (a chain of tapered capsules)."""
    spheres = [mf.Manifold.sphere(float(r), segments).translate(tuple(map(float, p))) for p, r in zip(points, radii)]
    hulls = [mf.Manifold.batch_hull([a, b]) for a, b in zip(spheres[:-1], spheres[1:])]
    return mf.Manifold.batch_boolean(hulls, mf.OpType.Add)


def ellipsoid(center: tuple[float, float, float], radii: tuple[float, float, float], segments: int = 24) -> mf.Manifold:
    return mf.Manifold.sphere(1.0, segments).scale(radii).translate(center)


def capsule(a: np.ndarray, b: np.ndarray, radius: float, segments: int = 16) -> mf.Manifold:
    return tube(np.array([a, b]), np.array([radius, radius]), segments)


def to_trimesh(solid: mf.Manifold) -> trimesh.Trimesh:
    mesh = solid.to_mesh64()
    return trimesh.Trimesh(np.asarray(mesh.vert_properties)[:, :3], np.asarray(mesh.tri_verts), process=False)


def from_trimesh(mesh: trimesh.Trimesh) -> mf.Manifold:
    # copies: manifold3d takes only writable arrays, and a mesh made by `to_trimesh` holds read-only views
    vertices = np.array(mesh.vertices, dtype=np.float64, order="C")
    solid = mf.Manifold(mf.Mesh64(vertices, np.array(mesh.faces, dtype=np.uint64, order="C")))
    if solid.status() != mf.Error.NoError:
        raise ValueError(f"mesh is not a valid manifold: {solid.status()}")
    return solid


def vertex_distance(a: mf.Manifold, b: mf.Manifold) -> float:
    """The distance between the closest vertices of two solids: for saying how far apart they are (manifold3d's
    `min_gap` is exact but slow over long distances: seconds for two 4k-triangle capsules 14 cm apart)."""
    points = [np.asarray(s.to_mesh64().vert_properties)[:, :3] for s in (a, b)]
    return float(cKDTree(points[1]).query(points[0])[0].min())
