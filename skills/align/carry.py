"""The carry's path to the alignment pose: `align` checks the alignment poses, and here also the joint-space
motions between them. A motion from the lift to a pose far across the table can fold an arm down on the
way (measured: a hand swept through the table at 499 N, dropping its piece, between two poses that both
cleared it). Each motion is sampled along the straight line in joint space (ruckig's time-synchronised
profiles stay near it): the arm's links from the elbow on, its hand (the boxes of skills/hand.py, the
fingers on the piece) and the piece it holds must stay `TABLE_CLEARANCE_M` above the table, less
`DIP_TOLERANCE_M`, or no more than that below where the motion starts if that is lower already (just after
the lift, a piece is a centimetre or two above the table); at its end too (the alignment-pose check looks
at the links from the elbow on, not at the hand or the piece: a hand planned 1 cm into the table was held
there, its piece 80 mm off). The IK solutions behind such a dip are on another branch than where the arm
stands (three joints turned by 2-3 rad, the hand about where it was); `align` then solves the standoff from
where the arm stands, and leaves the pose out if that goes low too."""
from __future__ import annotations

import numpy as np

from skills.arm_clearance import lowest_link_z
from skills.context import SkillContext
from skills.hand import hand_corners

Goals = dict[str, np.ndarray]

PATH_SAMPLES = 16
TABLE_CLEARANCE_M = 0.02
DIP_TOLERANCE_M = 0.01


def lowest_at(ctx: SkillContext, arm: str, q: np.ndarray, carried_G: np.ndarray, finger_half: float) -> float:
    """How low (world z) the arm at `q` reaches: its links from the elbow on, its hand's boxes (fingers
    `finger_half` from the TCP) and `carried_G`, the points of the piece it holds (TCP frame)."""
    return _lowest(ctx, arm, q, _in_hand(carried_G, finger_half))


def _in_hand(carried_G: np.ndarray, finger_half: float) -> np.ndarray:
    """The hand's box corners and the held piece's points (TCP frame): what `_lowest` looks at below the wrist."""
    return np.vstack([hand_corners(finger_half), carried_G])


def _lowest(ctx: SkillContext, arm: str, q: np.ndarray, points_G: np.ndarray) -> float:
    X = ctx.kinematics.tcp_pose(arm, q)
    return min(lowest_link_z(ctx.kinematics.link_poses(arm, q)), float((points_G @ X[:3, :3].T + X[:3, 3])[:, 2].min()))


def joint_line(q0: np.ndarray, q1: np.ndarray) -> list[np.ndarray]:
    """`PATH_SAMPLES` joint positions along the straight line from q0 to q1, both ends included."""
    return [q0 + s * (q1 - q0) for s in np.linspace(0.0, 1.0, PATH_SAMPLES)]


def dips(ctx: SkillContext, arm: str, q0: np.ndarray, q1: np.ndarray, carried_G: np.ndarray,
         finger_half: float) -> float | None:
    """How low the motion from q0 to q1 takes the arm where it goes `DIP_TOLERANCE_M` below the table's
    clearance and below where it starts (None: it does not)."""
    points_G = _in_hand(carried_G, finger_half)
    lows = [_lowest(ctx, arm, q, points_G) for q in joint_line(q0, q1)]
    floor = min(ctx.cfg.scene.table.top_z + TABLE_CLEARANCE_M, lows[0]) - DIP_TOLERANCE_M
    return min(lows) if min(lows) < floor else None


def first_dip(ctx: SkillContext, path: list[Goals], carried_G: dict[str, np.ndarray],
              finger_halves: dict[str, float]) -> str | None:
    """What dips along the joint-space motions through `path` (the arms' goals at each waypoint, the first
    where they stand), or None."""
    for a, b in zip(path, path[1:]):
        for arm in b:
            if (z := dips(ctx, arm, a[arm], b[arm], carried_G[arm], finger_halves[arm])) is not None:
                return f"{arm} down to {(z - ctx.cfg.scene.table.top_z) * 100:.1f} cm above the table"
    return None
