"""Whether two arms at a pair of joint goals keep clear of each other and of the piece the other arm
holds: each Panda as capsules along its chain of joint origins (shoulder, upper arm, elbow, forearm,
wrist; radius `LINK_RADIUS_M`, about the links' own) plus the hand's boxes (skills/hand.py), the fingers
where they hold the piece. Cheap enough to check every alignment pose `align` considers, where Drake's
signed-distance queries on the links' meshes are not (they need clean meshes; the Panda's visual-derived
hulls have needle triangles)."""
from __future__ import annotations

import numpy as np

from skills.hand import FINGER_OPEN_HALF, hands_collide, points_in_hand

ARM_CHAIN = ("panda_link1", "panda_link3", "panda_link4", "panda_link5", "panda_link7", "panda_hand")
# The links from the elbow to the wrist: an IK solution can fold them down into the table the arms stand on
# (measured: an alignment pose 0.27 m up with right/panda_link6 pressing the table at 258 N). The hand is
# left out: at a grasp it is near the table by design, and the planners keep its fingertips above it.
TABLE_LINKS = ("panda_link3", "panda_link4", "panda_link5", "panda_link6", "panda_link7")
LINK_RADIUS_M = 0.065
SAMPLES_PER_SEGMENT = 8


def chain_segments(link_poses: dict[str, np.ndarray]) -> np.ndarray:
    """(K, 2, 3): the capsules' axes, from one joint origin of ARM_CHAIN to the next (world)."""
    origins = np.array([link_poses[name][:3, 3] for name in ARM_CHAIN])
    return np.stack([origins[:-1], origins[1:]], axis=1)


def lowest_link_z(link_poses: dict[str, np.ndarray]) -> float:
    """How low the arm's capsules from the elbow to the wrist reach (world z): the lowest of the
    TABLE_LINKS' joint origins, less LINK_RADIUS_M (the capsules between them are straight)."""
    return min(float(link_poses[name][2, 3]) for name in TABLE_LINKS) - LINK_RADIUS_M


def point_segment_distances(points: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """(N,) distance from each point to the nearest of the segments (K, 2, 3)."""
    a, b = segments[:, 0], segments[:, 1]  # (K, 3)
    ab = b - a
    length2 = np.maximum(np.einsum("kd,kd->k", ab, ab), 1e-12)
    t = np.clip(np.einsum("nkd,kd->nk", points[:, None, :] - a[None], ab) / length2, 0.0, 1.0)
    closest = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(points[:, None, :] - closest, axis=2).min(axis=1)


def _sampled(segments: np.ndarray) -> np.ndarray:
    s = np.linspace(0.0, 1.0, SAMPLES_PER_SEGMENT)[None, :, None]
    return (segments[:, :1] + s * (segments[:, 1:] - segments[:, :1])).reshape(-1, 3)


def arms_clash(segments_a: np.ndarray, segments_b: np.ndarray, margin: float) -> bool:
    """Whether two arms' capsules come within `margin` of each other."""
    return bool(point_segment_distances(_sampled(segments_a), segments_b).min() < 2 * LINK_RADIUS_M + margin)


def arm_touches(points: np.ndarray, segments: np.ndarray, tcp: np.ndarray, margin: float,
                finger_half: float = FINGER_OPEN_HALF) -> bool:
    """Whether any point (world) lies within `margin` of the arm's capsules or its hand at `tcp` (fingers
    `finger_half` from the TCP; default open)."""
    if len(points) == 0:
        return False
    near = point_segment_distances(points, segments) < LINK_RADIUS_M + margin
    return bool(near.any()) or points_in_hand((points - tcp[:3, 3]) @ tcp[:3, :3], margin, finger_half)


def clash(segments: dict[str, np.ndarray], tcps: dict[str, np.ndarray], held: dict[str, np.ndarray],
          margin: float, finger_halves: dict[str, float] | None = None) -> str | None:
    """What touches what at one pair of joint goals, or None when all is clear. `segments`/`tcps`: arm ->
    its capsules and TCP pose; `held`: arm -> the (world) points of the piece it holds; `finger_halves`:
    arm -> where its fingers are (closed on its piece; default open)."""
    (a, b) = tuple(segments)
    halves = {arm: FINGER_OPEN_HALF for arm in (a, b)} | (finger_halves or {})
    if hands_collide(tcps[a], tcps[b], margin, (halves[a], halves[b])):
        return f"the hands of {a} and {b} meet"
    if arms_clash(segments[a], segments[b], margin):
        return f"the arms {a} and {b} meet"
    for arm, other in ((a, b), (b, a)):
        if arm_touches(held[other], segments[arm], tcps[arm], margin, halves[arm]):
            return f"{arm} touches the piece {other} holds"
    return None
