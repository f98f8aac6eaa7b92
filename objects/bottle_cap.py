"""A bottle and a cap that fits over its neck, for the cap-close task.

The cap is a closed-top sleeve whose bore is the neck's outer radius (lip included) plus a radial
clearance, so seating it is a real peg-in-hole insertion. Assembled (both body frames equal) the cap
sits fully down with its ceiling `CEILING_GAP` above the rim: no contact, no penetration.
"""
from __future__ import annotations

import manifold3d as mf
import numpy as np

from objects.errors import ObjectError
from objects.fracture import Fragment
from objects.geometry import to_trimesh
from objects.shapes import make_shape

CAP_VERSION = 1
CLEARANCE = 0.0012  # radial, metres
CAP_WALL = 0.0025
CAP_TOP = 0.003
CAP_DEPTH = 0.016
CEILING_GAP = 0.0005


def bottle_and_cap(category: str, instance: int, scale: float = 1.0) -> list[Fragment]:
    bottle = make_shape(category, instance)
    if scale != 1.0:
        bottle = bottle.scale((scale, scale, scale))
    vertices = np.asarray(bottle.to_mesh64().vert_properties)[:, :3]
    top = float(vertices[:, 2].max())
    neck = vertices[vertices[:, 2] > top - CAP_DEPTH]
    neck_radius = float(np.hypot(neck[:, 0], neck[:, 1]).max())
    body_radius = float(np.hypot(vertices[:, 0], vertices[:, 1]).max())
    bore = neck_radius + CLEARANCE
    if bore + CAP_WALL > body_radius * 0.98:
        raise ObjectError(f"{category} instance {instance}: no neck to put a cap on (neck {neck_radius:.4f} m, body {body_radius:.4f} m)")
    bottom = top - CAP_DEPTH
    ceiling = top + CEILING_GAP
    outer = mf.Manifold.cylinder(ceiling + CAP_TOP - bottom, bore + CAP_WALL, bore + CAP_WALL, 48).translate((0, 0, bottom))
    inner = mf.Manifold.cylinder(ceiling - bottom + 0.002, bore, bore, 48).translate((0, 0, bottom - 0.002))
    cap = (outer - inner).as_original()
    parts = [bottle, cap]
    volumes = np.array([p.volume() for p in parts])
    centroids = np.array([to_trimesh(p).center_mass for p in parts])
    centre = (volumes[:, None] * centroids).sum(0) / volumes.sum()
    fragments = []
    for index, part in enumerate(parts):
        mesh = to_trimesh(part.translate(tuple(-centre)))
        tri_centres = mesh.triangles_center + centre
        radial = np.hypot(tri_centres[:, 0], tri_centres[:, 1])
        if index == 0:  # the neck's outside and rim, where the cap goes
            seam = tri_centres[:, 2] >= bottom - 0.001
        else:  # the cap's bore and ceiling
            seam = (radial < bore + 0.5 * CAP_WALL) & (tri_centres[:, 2] < ceiling + 0.5 * CAP_TOP)
        fragments.append(Fragment(np.asarray(mesh.vertices), np.asarray(mesh.faces, np.int64), seam, float(part.volume())))
    return fragments
