"""A bottle and a cap that fits over its neck, for the cap-close task.

Collision parts are built with the geometry rather than by coacd, which would bridge the bore:
the cap is 24 sleeve segments (each hull intrudes < 0.15 mm into the bore) plus its ceiling disc;
the bottle is the hull of its neck above the cap's rim plus coacd of the rest.

The cap is a closed-top sleeve whose bore is the neck's outer radius (lip included) plus a radial
clearance, so seating it is a real peg-in-hole insertion. Assembled (both body frames equal) the cap
sits fully down with its ceiling `CEILING_GAP` above the rim: no contact, no penetration.
"""
from __future__ import annotations

import manifold3d as mf
import numpy as np
import trimesh

from objects.decompose import convex_parts
from objects.errors import ObjectError
from objects.fracture import Fragment
from objects.geometry import to_trimesh
from objects.shapes import make_shape

CAP_VERSION = 2
CLEARANCE = 0.0012  # radial, metres
CAP_WALL = 0.0025
CAP_TOP = 0.003
CAP_DEPTH = {"PillBottle": 0.011}  # how far the cap reaches down the neck; others 0.016
CEILING_GAP = 0.0005
SLEEVE_SEGMENTS = 24
NECK_SPLIT_BELOW_CAP = 0.002  # the neck's single hull starts this far below the cap's rim


def _cap_parts(bore: float, bottom: float, ceiling: float) -> list[trimesh.Trimesh]:
    outer = bore + CAP_WALL
    parts = []
    edges = np.linspace(0.0, 2 * np.pi, SLEEVE_SEGMENTS + 1)
    for a0, a1 in zip(edges[:-1], edges[1:]):
        ring = [(r * np.cos(a), r * np.sin(a)) for r in (bore, outer) for a in (a0, a1)]
        points = [(x, y, z) for x, y in ring for z in (bottom, ceiling)]
        parts.append(trimesh.Trimesh(np.array(points)).convex_hull)
    angles = np.linspace(0.0, 2 * np.pi, 48, endpoint=False)
    disc = [(outer * np.cos(a), outer * np.sin(a), z) for a in angles for z in (ceiling, ceiling + CAP_TOP)]
    parts.append(trimesh.Trimesh(np.array(disc)).convex_hull)
    return parts


def _bottle_parts(bottle: mf.Manifold, split_z: float) -> list[trimesh.Trimesh]:
    upper, lower = bottle.split_by_plane((0.0, 0.0, 1.0), split_z)
    upper_v = np.asarray(upper.to_mesh64().vert_properties)[:, :3]
    lower_mesh = to_trimesh(lower)
    return [trimesh.Trimesh(upper_v).convex_hull, *convex_parts(lower_mesh.vertices, lower_mesh.faces)]


def bottle_and_cap(category: str, instance: int, scale: float = 1.0) -> list[Fragment]:
    bottle = make_shape(category, instance)
    if scale != 1.0:
        bottle = bottle.scale((scale, scale, scale))
    vertices = np.asarray(bottle.to_mesh64().vert_properties)[:, :3]
    top = float(vertices[:, 2].max())
    depth = CAP_DEPTH.get(category, 0.016) * scale
    neck = vertices[vertices[:, 2] > top - depth]
    neck_radius = float(np.hypot(neck[:, 0], neck[:, 1]).max())
    body_radius = float(np.hypot(vertices[:, 0], vertices[:, 1]).max())
    bore = neck_radius + CLEARANCE
    if neck_radius > body_radius * 0.97:
        raise ObjectError(f"{category} instance {instance}: no neck to put a cap on (neck {neck_radius:.4f} m, body {body_radius:.4f} m)")
    bottom = top - depth
    ceiling = top + CEILING_GAP
    outer = mf.Manifold.cylinder(ceiling + CAP_TOP - bottom, bore + CAP_WALL, bore + CAP_WALL, 48).translate((0, 0, bottom))
    inner = mf.Manifold.cylinder(ceiling - bottom + 0.002, bore, bore, 48).translate((0, 0, bottom - 0.002))
    cap = (outer - inner).as_original()
    parts = [bottle, cap]
    volumes = np.array([p.volume() for p in parts])
    centroids = np.array([to_trimesh(p).center_mass for p in parts])
    centre = (volumes[:, None] * centroids).sum(0) / volumes.sum()
    hulls = [_bottle_parts(bottle, bottom - NECK_SPLIT_BELOW_CAP), _cap_parts(bore, bottom, ceiling)]
    fragments = []
    for index, part in enumerate(parts):
        mesh = to_trimesh(part.translate(tuple(-centre)))
        tri_centres = mesh.triangles_center + centre
        radial = np.hypot(tri_centres[:, 0], tri_centres[:, 1])
        if index == 0:  # the neck's outside and rim, where the cap goes
            seam = tri_centres[:, 2] >= bottom - 0.001
        else:  # the cap's bore and ceiling
            seam = (radial < bore + 0.5 * CAP_WALL) & (tri_centres[:, 2] < ceiling + 0.5 * CAP_TOP)
        moved = tuple(h.copy().apply_translation(-centre) for h in hulls[index])
        fragments.append(Fragment(np.asarray(mesh.vertices), np.asarray(mesh.faces, np.int64), seam, float(part.volume()), moved))
    return fragments
