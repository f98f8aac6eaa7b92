"""Make a mesh that was not made for us one watertight solid, and say what that took.

Scans are rarely watertight single solids: they have holes, parts modelled apart that touch or overlap
(a mug's handle pushed into its wall, the convex parts of a V-HACD file), stray sheets and specks. Each
connected part is closed (trimesh's small-hole fill; MeshFix rebuilds a part that is still open or not a
manifold), the closed parts are united by a manifold3d boolean, and parts that only touch (gaps under
`touch_tolerance` of the size) are grown into each other by that gap first. What cannot become one solid
is refused with the reason: a surface with no volume (a plane, a cloth), solids apart from each other."""
from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from itertools import combinations

import manifold3d as mf
import networkx as nx
import numpy as np
import trimesh
from pymeshfix import MeshFix

from objects.errors import ObjectError
from objects.geometry import to_trimesh, vertex_distance

REPAIR_VERSION = 1  # bump when the repair changes: part of every external asset's cache key


@dataclass(frozen=True)
class RepairSettings:
    touch_tolerance: float = 1e-3  # separate solids closer than this times the bounding-box diagonal touch
    stray_fraction: float = 0.01  # a separate speck under this fraction of the volume is dropped
    flat_volume: float = 1e-6  # a part enclosing less than this times the diagonal cubed has no volume


@dataclass(frozen=True)
class RepairReport:
    """What the repair changed. Volumes in the file's units cubed; `scale` turns them into metres."""

    faces_read: int
    volume_before: float  # the triangles as read (approximate where they were open)
    volume_after: float
    faces_dropped: int = 0  # degenerate (zero area) or duplicate triangles
    holes_closed: int = 0
    parts_rebuilt: int = 0  # parts MeshFix rebuilt into a watertight manifold
    solids_merged: int = 0  # solids united into one by a boolean union (0: there was one)
    gap_closed: float = 0.0  # touching solids were grown into each other by this much
    strays_dropped: int = 0  # parts with no volume, or specks apart from the object
    scale: float = 1.0
    file: str = ""

    @property
    def changed(self) -> bool:
        return any((self.faces_dropped, self.holes_closed, self.parts_rebuilt, self.solids_merged, self.strays_dropped))

    def summary(self) -> str:
        cm3 = 1e6 * self.scale**3
        if not self.changed:
            return f"watertight, one solid: used as it is (volume {self.volume_after * cm3:.4g} cm^3)"
        changes = [text for count, text in (
            (self.holes_closed, f"{self.holes_closed} hole{'s' * (self.holes_closed != 1)} closed"),
            (self.parts_rebuilt, f"{self.parts_rebuilt} part{'s' * (self.parts_rebuilt != 1)} rebuilt watertight"),
            (self.solids_merged, f"{self.solids_merged} solids merged into one"
             + (f" (grown {self.gap_closed * self.scale * 1e3:.2g} mm into each other)" if self.gap_closed else "")),
            (self.faces_dropped, f"{self.faces_dropped} degenerate or duplicate faces dropped"),
            (self.strays_dropped, f"{self.strays_dropped} stray part{'s' * (self.strays_dropped != 1)} dropped"),
        ) if count]
        return (f"repaired: {', '.join(changes)}; volume {self.volume_before * cm3:.4g} -> "
                f"{self.volume_after * cm3:.4g} cm^3")

    def as_dict(self) -> dict:
        volumes = {"volume_before_m3": self.volume_before * self.scale**3,
                   "volume_after_m3": self.volume_after * self.scale**3}
        raw = {k: v for k, v in asdict(self).items() if k not in ("volume_before", "volume_after")}
        return {**raw, **volumes, "summary": self.summary()}


def repair(vertices: np.ndarray, faces: np.ndarray, where: str,
           settings: RepairSettings = RepairSettings()) -> tuple[trimesh.Trimesh, RepairReport]:
    """One watertight, outward-wound solid from checked raw arrays (`objects.mesh_read`), and what it took."""
    with np.errstate(divide="ignore", invalid="ignore"):  # trimesh's mass properties of the flat parts
        return _repair(vertices, faces, where, settings)


def _repair(vertices: np.ndarray, faces: np.ndarray, where: str,
            settings: RepairSettings) -> tuple[trimesh.Trimesh, RepairReport]:
    mesh = trimesh.Trimesh(vertices, faces, process=True, validate=True)  # merges vertices, drops degenerate faces
    mesh.remove_unreferenced_vertices()
    if len(mesh.faces) == 0:
        raise ObjectError(f"{where}: all {len(faces)} faces are degenerate (zero area)")
    diagonal = float(np.linalg.norm(mesh.extents))
    report = RepairReport(len(faces), 0.0, 0.0, faces_dropped=len(faces) - len(mesh.faces))
    parts = mesh.split(only_watertight=False, repair=False)  # holes are closed (and counted) below
    solids, open_edges = [], 0
    for part in parts:
        report = replace(report, volume_before=report.volume_before + abs(float(part.volume)))
        holes, edges = _holes(part)
        solid, rebuilt = _closed(part, holes) if len(part.faces) >= 4 else (None, 0)  # fewer: a stray in a soup
        if solid is None or solid.volume() < settings.flat_volume * diagonal**3:
            report, open_edges = replace(report, strays_dropped=report.strays_dropped + 1), open_edges + edges
            continue
        solids.append(solid)
        report = replace(report, holes_closed=report.holes_closed + holes, parts_rebuilt=report.parts_rebuilt + rebuilt)
    if not solids:
        raise ObjectError(f"{where} encloses no volume: {len(mesh.faces)} faces of open or flat surface "
                          f"({open_edges} open edges) that do not close into a solid (a plane, a cloth, a sheet?)")
    solid, report = _united(solids, diagonal, settings, report, where)
    report = replace(report, volume_after=solid.volume())
    if not report.changed and len(parts) == 1 and mesh.is_watertight:
        trimesh.repair.fix_normals(mesh)
        return mesh, report  # as read (vertex and face order kept)
    return to_trimesh(solid), report


def _holes(part: trimesh.Trimesh) -> tuple[int, int]:
    """(boundary loops, open edges) of a part."""
    edges = part.edges_sorted[trimesh.grouping.group_rows(part.edges_sorted, require_count=1)]
    if len(edges) == 0:
        return 0, 0
    return nx.number_connected_components(nx.Graph(edges.tolist())), len(edges)


def _closed(part: trimesh.Trimesh, holes: int) -> tuple[mf.Manifold | None, int]:
    """A part as a closed solid (None if it has none) and whether MeshFix rebuilt it."""
    if holes:
        trimesh.repair.fill_holes(part)  # triangles and quads, exactly
    if part.is_watertight:
        trimesh.repair.fix_normals(part)
        solid = _manifold(part.vertices, part.faces)
        if solid is not None and solid.volume() > 0:
            return solid, 0
    fix = MeshFix(np.ascontiguousarray(part.vertices, dtype=np.float64), np.ascontiguousarray(part.faces, np.int32))
    fix.repair()
    if len(fix.faces) == 0:
        return None, 1
    rebuilt = trimesh.Trimesh(fix.points, fix.faces, process=True)
    if not rebuilt.is_watertight:
        return None, 1
    trimesh.repair.fix_normals(rebuilt)
    return _manifold(rebuilt.vertices, rebuilt.faces), 1


def _manifold(vertices: np.ndarray, faces: np.ndarray) -> mf.Manifold | None:
    solid = mf.Manifold(mf.Mesh64(np.ascontiguousarray(vertices, dtype=np.float64),
                                  np.ascontiguousarray(faces, dtype=np.uint64)))
    return solid if solid.status() == mf.Error.NoError and not solid.is_empty() else None


def _united(solids: list[mf.Manifold], diagonal: float, settings: RepairSettings, report: RepairReport,
            where: str) -> tuple[mf.Manifold, RepairReport]:
    """The union of the closed parts as one solid: touching ones grown into each other, specks dropped."""
    if len(solids) == 1:
        return solids[0], report
    report = replace(report, solids_merged=len(solids))
    union = mf.Manifold.batch_boolean(solids, mf.OpType.Add)
    pieces = union.decompose()
    tolerance = settings.touch_tolerance * diagonal
    gap = _touching_gap(pieces, tolerance)
    if len(pieces) > 1 and gap is not None:
        grow = 2.0 * gap + 1e-5 * diagonal  # vertex normals lean at corners: grow by more than the gap
        union = mf.Manifold.batch_boolean([_grown(s, grow) for s in solids], mf.OpType.Add)
        pieces, report = union.decompose(), replace(report, gap_closed=grow)
    if len(pieces) > 1:
        total = sum(p.volume() for p in pieces)
        kept = [p for p in pieces if p.volume() >= settings.stray_fraction * total]
        report = replace(report, strays_dropped=report.strays_dropped + len(pieces) - len(kept))
        if len(kept) > 1:
            apart = min(vertex_distance(a, b) for a, b in combinations(kept, 2))
            raise ObjectError(f"{where} consists of {len(kept)} separate solids ({apart:.3g} apart at the closest, "
                              f"in the file's units); expected one object")
        union = kept[0]
    return union, report


def _touching_gap(pieces: list[mf.Manifold], tolerance: float) -> float | None:
    """The widest gap needed to join all `pieces` through gaps under `tolerance`, or None if they do not join."""
    graph = nx.Graph()
    graph.add_nodes_from(range(len(pieces)))
    for (i, a), (j, b) in combinations(enumerate(pieces), 2):
        gap = a.min_gap(b, tolerance)
        if gap < tolerance:
            graph.add_edge(i, j, weight=gap)
    if not nx.is_connected(graph):
        return None
    return max((w for _, _, w in nx.minimum_spanning_tree(graph).edges(data="weight")), default=0.0)


def _grown(solid: mf.Manifold, distance: float) -> mf.Manifold:
    """`solid` with every vertex moved `distance` out along its normal (same topology: still a manifold)."""
    mesh = to_trimesh(solid)
    grown = _manifold(mesh.vertices + distance * mesh.vertex_normals, mesh.faces)
    return solid if grown is None else grown
