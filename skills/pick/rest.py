"""Setting a piece down for the table to hold. The bottom piece of an upright object broken across lies
seam-up: every grasp of it comes from its seam's side (approaches come from above), so a hand on it sits
where the other piece comes in, whichever grasp it takes, and the pieces cannot meet in the air. The table
holds that piece instead: `pick` sets it down, as it lies, where the other arm reaches it well (the table's
centre), lets go, and the other arm brings its piece down onto it (`align` and `assemble` move that arm
alone, the alignment pose M being where the piece on the table lies; skills/task_state.TaskState.resting)."""
from __future__ import annotations

import numpy as np

from skills.geometry import rotation_about

YAWS_DEG = tuple(range(-180, 180, 30))  # turns about the vertical tried
LEVEL = 0.2  # a seam whose horizontal part is shorter than this (of its unit length) faces up: no turn preferred


def rest_yaws(seam_W: np.ndarray, site_xy: np.ndarray, towards_xy: np.ndarray) -> list[int]:
    """`YAWS_DEG` in the order to try them (degrees): nearest first to the turn that points the seam's
    horizontal part from `site_xy` towards `towards_xy` (the other arm's base: its piece then comes in from
    its own side), else nearest first to no turn."""
    level = np.asarray(seam_W[:2], dtype=float)
    wanted = 0.0
    if np.linalg.norm(level) >= LEVEL:
        to = np.asarray(towards_xy, dtype=float) - np.asarray(site_xy, dtype=float)
        wanted = np.degrees(np.arctan2(to[1], to[0]) - np.arctan2(level[1], level[0]))
    return sorted(YAWS_DEG, key=lambda yaw: (abs((yaw - wanted + 180.0) % 360.0 - 180.0), yaw))


def rest_poses(X_WG: np.ndarray, X_WP: np.ndarray, points_P: np.ndarray, site_xy: np.ndarray, table_z: float,
               drop_m: float, yaws: list[int]) -> list[tuple[np.ndarray, str]]:
    """Where the hand (TCP at X_WG, holding the piece at X_WP whose shape is `points_P`, model frame) lets go
    to set the piece down over `site_xy` (its centre) as it lies now, turned about the vertical through its
    centre by each of `yaws` (degrees) in turn, its lowest point `drop_m` above the table; each with what it
    does."""
    points_W = points_P @ X_WP[:3, :3].T + X_WP[:3, 3]
    centre = points_W.mean(axis=0)
    out = []
    for yaw in yaws:
        R = rotation_about(np.array([0.0, 0.0, 1.0]), np.radians(yaw))
        X = np.eye(4)
        X[:3, :3] = R @ X_WG[:3, :3]
        X[:3, 3] = R @ (X_WG[:3, 3] - centre) + centre
        X[:2, 3] += np.asarray(site_xy, dtype=float) - centre[:2]
        X[2, 3] += table_z + drop_m - float(((points_W - centre) @ R.T + centre)[:, 2].min())
        out.append((X, f"set it down at ({site_xy[0]:.2f}, {site_xy[1]:.2f}) m, turned {yaw} deg about the vertical, "
                       "for the table to hold"))
    return out
