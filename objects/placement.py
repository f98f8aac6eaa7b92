"""Initial piece poses on the table, as in the paper: one piece on each robot's side, random yaw,
a small tilt, resting just above the table top."""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from objects.asset import AssetRecord
from objects.errors import ObjectError

DROP_CLEARANCE = 0.001  # lowest point this far above the table top
MAX_TILT_DEG = 5.0
EXTRA_PIECE_SPACING = 0.12  # pieces beyond the first two go beside those, along x


def initial_poses(asset: AssetRecord, rng: np.random.Generator, *, table_top_z: float,
                  sides: tuple[np.ndarray, np.ndarray], max_tilt_deg: float = MAX_TILT_DEG) -> list[np.ndarray]:
    """World poses (4x4) of the piece BODY frames: piece k's centre of mass goes over side k % 2 (pieces
    beyond two are spread along x beside it), with a random yaw and a tilt of at most `max_tilt_deg`
    about a random horizontal axis, lowest collision vertex `DROP_CLEARANCE` above `table_top_z`."""
    if len(sides) != 2:
        raise ObjectError(f"initial_poses needs two side points (one per robot), got {len(sides)}")
    poses = []
    for k, piece in enumerate(asset.pieces):
        side = np.asarray(sides[k % 2], dtype=float)[:2]
        shift = EXTRA_PIECE_SPACING * ((k // 2 + 1) // 2) * (1 if (k // 2) % 2 else -1)
        tilt_axis = rng.uniform(0, 2 * np.pi)
        tilt = Rotation.from_rotvec(np.deg2rad(rng.uniform(0, max_tilt_deg)) * np.array([np.cos(tilt_axis), np.sin(tilt_axis), 0.0]))
        rotation = (tilt * Rotation.from_euler("z", rng.uniform(0, 2 * np.pi))).as_matrix()
        points = np.vstack([m.vertices for m in piece.collision_meshes()] + [piece.mesh().vertices])
        lowest = (points @ rotation.T)[:, 2].min()
        com_xy = (rotation @ piece.com)[:2]
        pose = np.eye(4)
        pose[:3, :3] = rotation
        pose[:2, 3] = side + np.array([shift, 0.0]) - com_xy
        pose[2, 3] = table_top_z + DROP_CLEARANCE - lowest
        poses.append(pose)
    return poses
