"""The Panda hand as the grasp planners see it, in the TCP frame (z the approach, y the line the fingers
close along, x across the pads): where the fingertip pads press, how wide `pick` opens for a grasp,
and whether the material between the pads supports the pads well enough that the piece cannot pivot.

A friction grasp holds a piece against turning only through the spread of its contact points: material
under one pad point (a corner of a thin edge) or under one row of pad points (a rim grasped 8 mm deep)
leaves a line about which the piece swings freely under its own weight and the carry's accelerations
(measured in the sim: 50 deg swings, then the piece falls out). `pad_support` finds the pad points
that press material; `holds_without_pivot` asks that they span an area."""
from __future__ import annotations

import numpy as np

from hw.panda import limits as panda
from hw.panda.model import PAD_SPHERES_XZ, TCP_OFFSET_M

FINGER_JOINT_Z_M = 0.0584  # the finger joints' origin on the hand's z axis (the Panda URDF)
# The pad points in the TCP frame: (x, z) of each fingertip sphere (the same on both fingers).
PAD_POINTS_XZ = tuple((x, z + FINGER_JOINT_Z_M - TCP_OFFSET_M) for x, z in PAD_SPHERES_XZ)
PAD_HALF_X, PAD_HALF_Z = 0.01, 0.012  # the pad area, TCP frame
PAD_REACH_M = 0.004  # material this close (in x and z) to a pad point carries it
PAD_TOLERANCE_M = 0.0015  # ... if it is this close to the outermost material on the finger's side
OPENING_MARGIN_M = 0.02  # open this much wider than the material between the pads


def between_pads(points_G: np.ndarray) -> np.ndarray:
    """(N,) bool: points (TCP frame) in the pad area, between the open fingers."""
    return (np.abs(points_G[:, 0]) <= PAD_HALF_X) & (np.abs(points_G[:, 2]) <= PAD_HALF_Z) & \
        (np.abs(points_G[:, 1]) < panda.GRIPPER_WIDTH_MAX / 2)


def pregrasp_width(points_G: np.ndarray) -> float:
    """How far to open for a grasp (m): the material between the pads (points in the TCP frame) plus a
    margin, so the fingers do not land on material beside it; fully open when unsure."""
    between = points_G[between_pads(points_G)]
    if len(between) == 0:
        return panda.GRIPPER_WIDTH_MAX
    return float(min(panda.GRIPPER_WIDTH_MAX, 2 * np.max(np.abs(between[:, 1])) + OPENING_MARGIN_M))


def pad_support(points_G: np.ndarray, tolerance: float = PAD_TOLERANCE_M) -> tuple[set, set]:
    """Per finger (the +y one, the -y one), the pad points (x, z) it presses material with: the finger
    stops at the outermost material between the pads on its side, so a pad point carries only material
    within `tolerance` of that, within `PAD_REACH_M` of it in x and z (a slanted face touches at its
    widest line only)."""
    inside = points_G[between_pads(points_G)]
    if len(inside) == 0:
        return set(), set()
    out = []
    for side in (1.0, -1.0):
        y = side * inside[:, 1]
        touching = inside[y >= y.max() - tolerance]
        out.append({(x, z) for x, z in PAD_POINTS_XZ
                    if np.any((np.abs(touching[:, 0] - x) <= PAD_REACH_M) & (np.abs(touching[:, 2] - z) <= PAD_REACH_M))})
    return out[0], out[1]


def holds_without_pivot(points_G: np.ndarray) -> bool:
    """Whether both fingers press material and the pad points pressing it span an area: no line through
    all of them for the piece to pivot about."""
    plus, minus = pad_support(points_G)
    union = np.array(sorted(plus | minus)).reshape(-1, 2)
    return bool(plus) and bool(minus) and len(union) >= 3 and \
        np.linalg.matrix_rank(union - union.mean(axis=0), tol=1e-4) == 2


# The hand as three boxes in the TCP frame, fingers open: (centre, half extents).
FINGER_OPEN_HALF, FINGER_THICK, FINGER_LEN = 0.04, 0.02, 0.05
PALM_HALF_X, PALM_HALF_Y, PALM_DEPTH = 0.035, 0.11, 0.08
WRIST_HALF, WRIST_END = 0.045, 0.21  # behind the palm, up to link 7's flange
HAND_BOXES = (
    (np.array([0.0, 0.0, (PAD_HALF_Z - FINGER_LEN) / 2]),
     np.array([PAD_HALF_X, FINGER_OPEN_HALF + FINGER_THICK, (PAD_HALF_Z + FINGER_LEN) / 2])),
    (np.array([0.0, 0.0, -FINGER_LEN - PALM_DEPTH / 2]), np.array([PALM_HALF_X, PALM_HALF_Y, PALM_DEPTH / 2])),
    (np.array([0.0, 0.0, -(FINGER_LEN + PALM_DEPTH + WRIST_END) / 2]),
     np.array([WRIST_HALF, WRIST_HALF, (WRIST_END - FINGER_LEN - PALM_DEPTH) / 2])),
)
HAND_CORNERS = np.array([c + h * np.array([sx, sy, sz]) for c, h in HAND_BOXES
                         for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])


def _boxes_overlap(Ra: np.ndarray, ca: np.ndarray, ha: np.ndarray, Rb: np.ndarray, cb: np.ndarray,
                   hb: np.ndarray) -> bool:
    """Separating-axis test for two oriented boxes (rotations, centres, half extents; one frame)."""
    axes = [*Ra.T, *Rb.T] + [np.cross(a, b) for a in Ra.T for b in Rb.T]
    d = cb - ca
    for axis in axes:
        n = np.linalg.norm(axis)
        if n < 1e-9:
            continue
        axis = axis / n
        if abs(d @ axis) > np.abs(Ra.T @ axis) @ ha + np.abs(Rb.T @ axis) @ hb:
            return False
    return True


def hands_collide(X_a: np.ndarray, X_b: np.ndarray, margin: float = 0.0) -> bool:
    """Whether two open hands at TCP poses X_a, X_b (one frame) overlap, boxes grown by `margin`."""
    for ca, ha in HAND_BOXES:
        for cb, hb in HAND_BOXES:
            if _boxes_overlap(X_a[:3, :3], X_a[:3, :3] @ ca + X_a[:3, 3], ha + margin,
                              X_b[:3, :3], X_b[:3, :3] @ cb + X_b[:3, 3], hb + margin):
                return True
    return False


def points_in_hand(points_G: np.ndarray, margin: float = 0.0) -> bool:
    """Whether any point (TCP frame) lies inside the open fingers' sweep or the palm, grown by `margin`."""
    x, y, z = np.abs(points_G[:, 0]), np.abs(points_G[:, 1]), points_G[:, 2]
    fingers = (x <= PAD_HALF_X + margin) & (y <= FINGER_OPEN_HALF + FINGER_THICK + margin) & \
        (z >= -FINGER_LEN - margin) & (z <= PAD_HALF_Z + margin)
    palm = (z < -FINGER_LEN) & (z >= -FINGER_LEN - PALM_DEPTH) & (x <= PALM_HALF_X + margin) & \
        (y <= PALM_HALF_Y + margin)
    return bool(np.any(fingers | palm))


HAND_CLEARANCE_M = 0.005  # the hands, and each hand and the other piece, stay this far apart once assembled
SWEEP_M = 0.15  # ... and a hand clears the other piece over this much of the assembly line


def assembly_sweep(direction: np.ndarray, sign: float, length: float = SWEEP_M, steps: int = 7) -> np.ndarray:
    """(steps, 3) offsets of a hand from where it ends assembled, relative to the other piece, over the
    last `length` of the assembly: piece 2 comes in along -d (its hand is at +s d on the way), piece 1
    along +d (`sign` +1 for piece 2's hand, -1 for piece 1's); `direction` d in the object frame."""
    d = np.asarray(direction, dtype=float)
    return np.outer(np.linspace(0.0, length, steps), sign * d / np.linalg.norm(d))


def clear_once_assembled(hand: np.ndarray, other_pieces: list[np.ndarray], other_hands: list[np.ndarray],
                         sweep: np.ndarray, margin: float) -> bool:
    """Whether a hand (TCP pose in the unbroken object's frame, where it ends once the pieces are
    assembled) stays `margin` clear of the other pieces' points (same frame) at each of the `sweep`
    offsets (K, 3: where the hand is relative to them on the way in) and of the other hands (TCP poses)
    where they end."""
    for offset in sweep:
        X = hand.copy()
        X[:3, 3] = hand[:3, 3] + offset
        if any(points_in_hand((points - X[:3, 3]) @ X[:3, :3], margin) for points in other_pieces):
            return False
    return not any(hands_collide(hand, other, margin) for other in other_hands)
