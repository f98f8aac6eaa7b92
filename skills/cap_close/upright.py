"""The bottle and the cap as bodies of revolution standing near upright: measured from the camera's
clouds (circle fits of slices, the cap's top disc) or from the simulator's truth, and how far a cap is
from seated on its bottle."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from models.planner import PlanningError
from skills.geometry import frame_with_z

SEATED_TOP_ABOVE_RIM_M = 0.0035  # objects/bottle_cap.py: CEILING_GAP + CAP_TOP


@dataclass(frozen=True)
class Upright:
    """A body of revolution standing near upright: its axis (unit, up), the axis point at its top (the
    bottle's rim, the cap's top face), its lowest height, and radius by height ((z, r) rows, world z)."""

    top: np.ndarray
    axis: np.ndarray
    bottom_z: float
    profile: np.ndarray
    rotation: np.ndarray | None = None  # the piece frame's, where known (truth); else the turn is arbitrary

    def frame(self) -> np.ndarray:
        """A frame at `top` with z along the axis."""
        X = np.eye(4)
        X[:3, :3] = frame_with_z(self.axis) if self.rotation is None else self.rotation
        X[:3, 3] = self.top
        return X

    def point_at(self, z: float) -> np.ndarray:
        """The axis point at world height z."""
        return self.top + self.axis * (z - self.top[2]) / self.axis[2]


def fit_circle(xy: np.ndarray) -> tuple[np.ndarray, float]:
    """Least-squares circle through 2-D points (Kasa): centre, radius. Works on a partial arc."""
    A = np.c_[2 * xy, np.ones(len(xy))]
    b = (xy ** 2).sum(1)
    sol, *_ = np.linalg.lstsq(A, b, rcond=None)
    centre = sol[:2]
    return centre, float(np.sqrt(max(sol[2] + centre @ centre, 0.0)))


def bottle_from_cloud(points: np.ndarray, slice_m: float = 0.006, min_points: int = 12) -> Upright:
    """The bottle's axis from circle fits of horizontal slices of its (partial) cloud: a line through the
    slice centres of the body weighted by their point counts; the rim at the cloud's top on that line."""
    z_low, z_top = float(points[:, 2].min()), float(points[:, 2].max())
    rows = []
    for z0 in np.arange(z_low + slice_m, z_top - 0.5 * slice_m, slice_m):
        inside = points[(points[:, 2] >= z0) & (points[:, 2] < z0 + slice_m)]
        if len(inside) >= min_points:
            centre, radius = fit_circle(inside[:, :2])
            rows.append((z0 + 0.5 * slice_m, *centre, radius, len(inside)))
    if len(rows) < 3:
        raise PlanningError(f"the bottle's cloud has too few slices for an axis ({len(rows)} of >= 3)")
    table = np.array(rows)
    z, centres, radii, weights = table[:, 0], table[:, 1:3], table[:, 3], table[:, 4]
    # centre(z) = c0 + k z: the axis, by weighted least squares (a bottle stands within a few degrees)
    A = np.c_[np.ones_like(z), z] * np.sqrt(weights)[:, None]
    coef, *_ = np.linalg.lstsq(A, centres * np.sqrt(weights)[:, None], rcond=None)
    axis = np.array([coef[1, 0], coef[1, 1], 1.0])
    axis /= np.linalg.norm(axis)
    top = np.array([coef[0, 0] + coef[1, 0] * z_top, coef[0, 1] + coef[1, 1] * z_top, z_top])
    return Upright(top, axis, z_low, np.c_[z, radii])


def cap_from_cloud(points: np.ndarray, table_z: float, disc_m: float = 0.002,
                   axis: np.ndarray | None = None) -> Upright:
    """The cap stands on its open end: its top disc (all of it faces the overhead camera) gives the axis
    point and radius; the axis is vertical, or `axis` where it is known (a cap seated on a tilted neck,
    whose highest points are one edge of its top, not its top); its height reaches down to the table."""
    axis = np.array([0.0, 0.0, 1.0]) if axis is None else np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    R = frame_with_z(axis)
    local = points @ R  # the cloud in a frame whose z is the axis
    h_top = float(local[:, 2].max())
    disc = local[local[:, 2] > h_top - disc_m]
    if len(disc) < 8:
        raise PlanningError(f"the cap's top face shows only {len(disc)} points")
    centre = 0.5 * (disc[:, :2].min(0) + disc[:, :2].max(0))  # the mean leans towards the side seen below the rim
    radius = float(np.linalg.norm(disc[:, :2] - centre, axis=1).max())
    top = R @ np.r_[centre, h_top]
    return Upright(top, axis, table_z, np.array([[0.5 * (top[2] + table_z), radius]]))


def upright_from_truth(X_WP: np.ndarray, vertices: np.ndarray, slice_m: float = 0.006) -> Upright:
    """The same description from a piece's true pose and its mesh (object frame: z is the axis)."""
    local_top = float(vertices[:, 2].max())
    radial = np.hypot(vertices[:, 0], vertices[:, 1])
    rows = []
    for z0 in np.arange(vertices[:, 2].min(), local_top, slice_m):
        inside = (vertices[:, 2] >= z0) & (vertices[:, 2] < z0 + slice_m)
        if inside.any():
            rows.append(((X_WP @ [0, 0, z0 + 0.5 * slice_m, 1.0])[2], float(radial[inside].max())))
    world = vertices @ X_WP[:3, :3].T + X_WP[:3, 3]
    return Upright((X_WP @ [0.0, 0.0, local_top, 1.0])[:3], X_WP[:3, 2].copy(), float(world[:, 2].min()),
                   np.array(rows), X_WP[:3, :3].copy())


def seating_error(X_bottle: np.ndarray, X_cap: np.ndarray, top_local_z: float) -> tuple[float, float, float]:
    """How far a cap is from seated on its bottle, both frames the unbroken object's: (axial offset of the
    cap along the bottle's axis, m, positive = too high; radial offset at the cap's top, m; tilt between
    the axes, deg). The turn about the axis does not count: the cap is symmetric."""
    top_cap = (X_cap @ [0.0, 0.0, top_local_z, 1.0])[:3]
    top_seated = (X_bottle @ [0.0, 0.0, top_local_z, 1.0])[:3]
    axis = X_bottle[:3, 2]
    d = top_cap - top_seated
    axial = float(d @ axis)
    radial = float(np.linalg.norm(d - axial * axis))
    tilt = float(np.degrees(np.arccos(np.clip(X_cap[:3, 2] @ axis, -1.0, 1.0))))
    return axial, radial, tilt
