"""Piece files must fit together as one broken object: every piece meets the others along seams (surfaces
within `SEAM_TOLERANCE` of the size), and no two interpenetrate beyond seam noise. Files 20 cm apart, or
one piece pushed 80 % into another, are a mistake (units, poses, the wrong files), not an object."""
from __future__ import annotations

from itertools import combinations

import manifold3d as mf
import networkx as nx
import numpy as np

from objects.errors import ObjectError
from objects.geometry import vertex_distance

SEAM_TOLERANCE = 2e-3  # times the assembled object's bounding-box diagonal: surfaces this close share a seam
MAX_OVERLAP = 0.05  # of the smaller piece's volume: more than this is interpenetration


def check_fit(solids: list[mf.Manifold], names: list[str], diagonal: float) -> None:
    """ObjectError unless the pieces (in their assembled poses) form one connected set of seams and overlap
    each other by at most `MAX_OVERLAP` of the smaller piece."""
    tolerance = SEAM_TOLERANCE * diagonal
    graph = nx.Graph()
    graph.add_nodes_from(range(len(solids)))
    for (i, a), (j, b) in combinations(enumerate(solids), 2):
        if not _boxes_meet(a, b, tolerance):
            continue
        overlap, smaller = (a ^ b).volume(), min(a.volume(), b.volume())
        if overlap > MAX_OVERLAP * smaller:
            raise ObjectError(f"piece files {names[i]} and {names[j]} interpenetrate: they overlap by "
                              f"{100 * overlap / smaller:.0f} % of the smaller piece (at most {MAX_OVERLAP:.0%} is "
                              "seam noise); pieces of one object meet at their seams")
        if overlap > 0 or a.min_gap(b, tolerance) < tolerance:
            graph.add_edge(i, j)
    if nx.is_connected(graph):
        return
    apart = sorted(min(reversed(list(nx.connected_components(graph))), key=len))  # later files named apart
    rest = [k for k in range(len(solids)) if k not in apart]
    distance, j, i = min((vertex_distance(solids[i], solids[j]), j, i) for i in apart for j in rest)
    raise ObjectError(f"piece file {names[i]} shares no seam with the other pieces: {distance * 100:.3g} cm from "
                      f"{names[j]} at the closest (pieces must touch within {tolerance * 1e3:.2g} mm)")


def _boxes_meet(a: mf.Manifold, b: mf.Manifold, tolerance: float) -> bool:
    (a_lo, a_hi), (b_lo, b_hi) = _box(a), _box(b)
    return bool(np.all(a_lo <= b_hi + tolerance) and np.all(b_lo <= a_hi + tolerance))


def _box(solid: mf.Manifold) -> np.ndarray:
    """(low corner, high corner) as a (2, 3) array."""
    return np.reshape(solid.bounding_box(), (2, 3))
