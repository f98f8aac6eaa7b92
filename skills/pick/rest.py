"""Setting a piece down for the table to hold. The bottom piece of an upright object broken across lies
seam-up: every grasp of it comes from its seam's side (approaches come from above), so a hand on it sits
where the other piece comes in, whichever grasp it takes, and the pieces cannot meet in the air. The table
holds that piece instead: `pick` sets it down, as it lies, where the other arm reaches it well (the table's
centre), lets go, and the other arm brings its piece down onto it (`align` and `assemble` move that arm
alone, the alignment pose M being where the piece on the table lies; skills/task_state.TaskState.resting)."""
from __future__ import annotations

import numpy as np

from skills.geometry import rotation_about

YAWS_DEG = (0, 30, -30, 60, -60, 90, -90, 120, -120, 150, -150, 180)  # about the vertical, tried in turn


def rest_poses(X_WG: np.ndarray, X_WP: np.ndarray, points_P: np.ndarray, site_xy: np.ndarray, table_z: float,
               drop_m: float) -> list[tuple[np.ndarray, str]]:
    """Where the hand (TCP at X_WG, holding the piece at X_WP whose shape is `points_P`, model frame) lets go
    to set the piece down over `site_xy` (its centre) as it lies now, turned about the vertical through its
    centre by each of `YAWS_DEG` in turn, its lowest point `drop_m` above the table; each with what it does."""
    points_W = points_P @ X_WP[:3, :3].T + X_WP[:3, 3]
    centre = points_W.mean(axis=0)
    out = []
    for yaw in YAWS_DEG:
        R = rotation_about(np.array([0.0, 0.0, 1.0]), np.radians(yaw))
        X = np.eye(4)
        X[:3, :3] = R @ X_WG[:3, :3]
        X[:3, 3] = R @ (X_WG[:3, 3] - centre) + centre
        X[:2, 3] += np.asarray(site_xy, dtype=float) - centre[:2]
        X[2, 3] += table_z + drop_m - float(((points_W - centre) @ R.T + centre)[:, 2].min())
        out.append((X, f"set it down at ({site_xy[0]:.2f}, {site_xy[1]:.2f}) m, turned {yaw} deg about the vertical, "
                       "for the table to hold"))
    return out
