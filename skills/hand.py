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
from hw.panda.model import HAND_HULL_Z_M, PAD_SPHERES_XZ, TCP_OFFSET_M

FINGER_JOINT_Z_M = 0.0584  # the finger joints' origin on the hand's z axis (the Panda URDF)
# The pad points in the TCP frame: (x, z) of each fingertip sphere (the same on both fingers).
PAD_POINTS_XZ = tuple((x, z + FINGER_JOINT_Z_M - TCP_OFFSET_M) for x, z in PAD_SPHERES_XZ)
PAD_HALF_X, PAD_HALF_Z = 0.01, 0.012  # the pad area, TCP frame
PAD_REACH_M = 0.004  # material this close (in x and z) to a pad point carries it
PAD_TOLERANCE_M = 0.0015  # ... if it is this close to the outermost material on the finger's side
OPENING_MARGIN_M = 0.02  # open this much wider than the material between the pads
_PAD_X = np.array([x for x, _ in PAD_POINTS_XZ])
_PAD_Z = np.array([z for _, z in PAD_POINTS_XZ])


def between_pads(points_G: np.ndarray, half_width: float = panda.GRIPPER_WIDTH_MAX / 2, margin: float = 0.0
                 ) -> np.ndarray:
    """(N,) bool: points (TCP frame) in the pad area grown by `margin`, between fingers `half_width` from the
    TCP (default open)."""
    return (np.abs(points_G[:, 0]) <= PAD_HALF_X + margin) & (np.abs(points_G[:, 2]) <= PAD_HALF_Z + margin) & \
        (np.abs(points_G[:, 1]) < half_width)


class PointSets:
    """Several sets of points, each in its own grasp's TCP frame, in one array: a planner checks many
    grasps at once. `points` (T, 3); `owner` (T,): the set each point belongs to, ascending; `count` sets."""

    def __init__(self, points: np.ndarray, owner: np.ndarray, count: int) -> None:
        self.points, self.owner, self.count = points, owner, count
        self.sizes = np.bincount(owner, minlength=count)
        self._starts = (np.cumsum(self.sizes) - self.sizes)[self.sizes > 0]  # each non-empty set's first point

    @classmethod
    def one(cls, points_G: np.ndarray) -> PointSets:
        return cls(points_G, np.zeros(len(points_G), dtype=np.intp), 1)

    def subset(self, keep: np.ndarray) -> PointSets:
        """The points where `keep` ((T,) bool) holds, in the same sets."""
        return PointSets(self.points[keep], self.owner[keep], self.count)

    def max(self, values: np.ndarray) -> np.ndarray:
        """(count,) the largest of `values` ((T,), one per point) in each set; -inf in an empty one."""
        out = np.full(self.count, -np.inf)
        if len(values):
            out[self.owner[self._starts]] = np.maximum.reduceat(values, self._starts)
        return out


def widest_between_pads(sets_G: PointSets) -> np.ndarray:
    """(count,) per set of points, the largest |y| among those between the pads; -inf where none is."""
    between = between_pads(sets_G.points)
    return sets_G.max(np.where(between, np.abs(sets_G.points[:, 1]), -np.inf))


def pregrasp_widths(sets_G: PointSets) -> np.ndarray:
    """(count,) `pregrasp_width` of each set of points."""
    widest = widest_between_pads(sets_G)
    return np.where(widest > -np.inf, np.minimum(panda.GRIPPER_WIDTH_MAX, 2 * widest + OPENING_MARGIN_M),
                    panda.GRIPPER_WIDTH_MAX)


def pregrasp_width(points_G: np.ndarray) -> float:
    """How far to open for a grasp (m): the material between the pads (points in the TCP frame) plus a
    margin, so the fingers do not land on material beside it; fully open when unsure."""
    return float(pregrasp_widths(PointSets.one(points_G))[0])


def pad_contacts(sets_G: PointSets, tolerance: float = PAD_TOLERANCE_M) -> np.ndarray:
    """(count, 2, len(PAD_POINTS_XZ)) bool: per set of points, per finger (the +y one, the -y one),
    which pad points press material (`pad_support`)."""
    between = between_pads(sets_G.points)
    inside = sets_G if between.all() else sets_G.subset(between)
    pressed = np.zeros((sets_G.count, 2, len(PAD_POINTS_XZ)), dtype=bool)
    for finger, side in enumerate((1.0, -1.0)):
        y = side * inside.points[:, 1]
        touching = np.flatnonzero(y >= inside.max(y)[inside.owner] - tolerance)  # the finger stops on these
        x, z = inside.points[touching, 0:1], inside.points[touching, 2:3]
        point, pad = np.nonzero((np.abs(x - _PAD_X) <= PAD_REACH_M) & (np.abs(z - _PAD_Z) <= PAD_REACH_M))
        pressed[inside.owner[touching[point]], finger, pad] = True
    return pressed


def pad_support(points_G: np.ndarray, tolerance: float = PAD_TOLERANCE_M) -> tuple[set, set]:
    """Per finger (the +y one, the -y one), the pad points (x, z) it presses material with: the finger
    stops at the outermost material between the pads on its side, so a pad point carries only material
    within `tolerance` of that, within `PAD_REACH_M` of it in x and z (a slanted face touches at its
    widest line only)."""
    plus, minus = pad_contacts(PointSets.one(points_G), tolerance)[0]
    return ({xz for xz, pressed in zip(PAD_POINTS_XZ, plus) if pressed},
            {xz for xz, pressed in zip(PAD_POINTS_XZ, minus) if pressed})


def _spans_area(pad_points_xz: list[tuple[float, float]]) -> bool:
    """Whether pad points (x, z) span an area: no line through all of them."""
    union = np.array(sorted(pad_points_xz)).reshape(-1, 2)
    return len(union) >= 3 and np.linalg.matrix_rank(union - union.mean(axis=0), tol=1e-4) == 2


# Per subset of the pad points (bit i: PAD_POINTS_XZ[i]), whether it spans an area.
_PAD_BITS = 1 << np.arange(len(PAD_POINTS_XZ))
_SUBSET_SPANS_AREA = np.array([_spans_area([xz for i, xz in enumerate(PAD_POINTS_XZ) if subset & (1 << i)])
                               for subset in range(1 << len(PAD_POINTS_XZ))])


def contacts_hold_without_pivot(contacts: np.ndarray) -> np.ndarray:
    """(...) bool, from `pad_contacts` (..., 2, P): both fingers press material and the pad points
    pressing it span an area."""
    pressed = contacts[..., 0, :] | contacts[..., 1, :]
    return np.any(contacts[..., 0, :], axis=-1) & np.any(contacts[..., 1, :], axis=-1) & \
        _SUBSET_SPANS_AREA[pressed @ _PAD_BITS]


def holds_without_pivot(points_G: np.ndarray) -> bool:
    """Whether both fingers press material and the pad points pressing it span an area: no line through
    all of them for the piece to pivot about."""
    return bool(contacts_hold_without_pivot(pad_contacts(PointSets.one(points_G)))[0])


# The hand as three boxes in the TCP frame: the fingers (with the material between them), the palm, the
# wrist. FINGER_THICK: from a finger's contact face to its back (the sim's finger body, hw/panda/model.py).
# FINGER_LEN: from the TCP back to the palm's face, PALM_DEPTH: the palm's extent behind it, both those of
# the hand's collision hull (hw/panda/model.HAND_HULL_Z_M): material planned up to 50 mm deep between the
# fingers met the palm 12-18 mm before the grasp pose in 20 of 100 oracle episodes (3 of them assembled).
FINGER_OPEN_HALF, FINGER_THICK = 0.04, 0.026
FINGER_LEN = TCP_OFFSET_M - HAND_HULL_Z_M[1]
PALM_HALF_X, PALM_HALF_Y, PALM_DEPTH = 0.035, 0.11, HAND_HULL_Z_M[1] - HAND_HULL_Z_M[0]
WRIST_HALF, WRIST_END = 0.045, 0.21  # behind the palm, up to link 7's flange


def hand_boxes(finger_half: float = FINGER_OPEN_HALF) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
    """(centre, half extents) of the hand's boxes, TCP frame, the fingers' contact faces `finger_half`
    from the TCP (open: FINGER_OPEN_HALF; holding a piece: half its width between the pads)."""
    return (
        (np.array([0.0, 0.0, (PAD_HALF_Z - FINGER_LEN) / 2]),
         np.array([PAD_HALF_X, finger_half + FINGER_THICK, (PAD_HALF_Z + FINGER_LEN) / 2])),
        (np.array([0.0, 0.0, -FINGER_LEN - PALM_DEPTH / 2]), np.array([PALM_HALF_X, PALM_HALF_Y, PALM_DEPTH / 2])),
        (np.array([0.0, 0.0, -(FINGER_LEN + PALM_DEPTH + WRIST_END) / 2]),
         np.array([WRIST_HALF, WRIST_HALF, (WRIST_END - FINGER_LEN - PALM_DEPTH) / 2])),
    )


def hand_corners(finger_half: float = FINGER_OPEN_HALF) -> np.ndarray:
    """(24, 3): the corners of the hand's boxes (`hand_boxes`), TCP frame."""
    return np.array([c + h * np.array([sx, sy, sz]) for c, h in hand_boxes(finger_half)
                     for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])


HAND_BOXES = hand_boxes()
HAND_CORNERS = hand_corners()


def held_finger_halves(sets_G: PointSets) -> np.ndarray:
    """(count,) where the fingers stop when they close on each set of points (TCP frame): half the
    widest material between the pads (the Panda's fingers close symmetrically); fully open if none."""
    widest = widest_between_pads(sets_G)
    return np.where(widest > -np.inf, np.minimum(widest, FINGER_OPEN_HALF), FINGER_OPEN_HALF)


def held_finger_half(points_G: np.ndarray) -> float:
    """`held_finger_halves` of one set of points."""
    return float(held_finger_halves(PointSets.one(points_G))[0])


def _boxes_overlap(Ra: np.ndarray, ca: np.ndarray, ha: np.ndarray, Rb: np.ndarray, cb: np.ndarray,
                   hb: np.ndarray) -> bool:
    """Separating-axis test for two oriented boxes (rotations, centres, half extents; one frame)."""
    axes = np.vstack([Ra.T, Rb.T, np.cross(Ra.T[:, None, :], Rb.T[None, :, :]).reshape(9, 3)])
    norms = np.linalg.norm(axes, axis=1)
    some = norms >= 1e-9  # parallel edges give no axis
    axes = axes[some] / norms[some, None]
    return not np.any(np.abs(axes @ (cb - ca)) > np.abs(axes @ Ra) @ ha + np.abs(axes @ Rb) @ hb)


def hands_collide(X_a: np.ndarray, X_b: np.ndarray, margin: float = 0.0,
                  finger_halves: tuple[float, float] = (FINGER_OPEN_HALF, FINGER_OPEN_HALF)) -> bool:
    """Whether two hands at TCP poses X_a, X_b (one frame) overlap, boxes grown by `margin`, their fingers
    `finger_halves` from the TCP (`hand_boxes`; default fully open)."""
    for ca, ha in hand_boxes(finger_halves[0]):
        for cb, hb in hand_boxes(finger_halves[1]):
            if _boxes_overlap(X_a[:3, :3], X_a[:3, :3] @ ca + X_a[:3, 3], ha + margin,
                              X_b[:3, :3], X_b[:3, :3] @ cb + X_b[:3, 3], hb + margin):
                return True
    return False


def points_in_hand(points_G: np.ndarray, margin: float = 0.0, finger_half: float = FINGER_OPEN_HALF) -> bool:
    """Whether any point (TCP frame) lies inside the fingers (and between them), `finger_half` from the
    TCP (default fully open: their sweep), or the palm, grown by `margin`."""
    x, y, z = np.abs(points_G[:, 0]), np.abs(points_G[:, 1]), points_G[:, 2]
    fingers = (x <= PAD_HALF_X + margin) & (y <= finger_half + FINGER_THICK + margin) & \
        (z >= -FINGER_LEN - margin) & (z <= PAD_HALF_Z + margin)
    palm = (z < -FINGER_LEN) & (z >= -FINGER_LEN - PALM_DEPTH) & (x <= PALM_HALF_X + margin) & \
        (y <= PALM_HALF_Y + margin)
    return bool(np.any(fingers | palm))


HAND_CLEARANCE_M = 0.005  # the hands, and each hand and the other piece, stay this far apart once assembled
# Grasps whose hands stay this far apart once assembled are tried first: a piece that shifts 3 mm and 1-2 deg
# in the grip on the lift moves its hand by about that much, and hands planned 5 mm apart then met at the push.
HAND_ROOM_M = 0.01
SWEEP_M = 0.15  # ... and a hand clears the other piece over this much of the assembly line


def assembly_sweep(direction: np.ndarray, sign: float, length: float = SWEEP_M, steps: int = 7) -> np.ndarray:
    """(steps, 3) offsets of a hand from where it ends assembled, relative to the other piece, over the
    last `length` of the assembly: piece 2 comes in along -d (its hand is at +s d on the way), piece 1
    along +d (`sign` +1 for piece 2's hand, -1 for piece 1's); `direction` d in the object frame."""
    d = np.asarray(direction, dtype=float)
    return np.outer(np.linspace(0.0, length, steps), sign * d / np.linalg.norm(d))


def on_own_side(hand: np.ndarray, normal: np.ndarray, offset: float, margin: float) -> bool:
    """Whether a hand at TCP pose `hand` (its boxes, fingers open) lies wholly where normal . p >= offset +
    `margin`: two hands on either side of one plane (the seam's, once assembled) cannot meet."""
    corners = HAND_CORNERS @ hand[:3, :3].T + hand[:3, 3]
    return bool(np.all(corners @ normal >= offset + margin))


def clear_once_assembled(hand: np.ndarray, other_pieces: list[np.ndarray], other_hands: list[np.ndarray],
                         sweep: np.ndarray, margin: float, finger_half: float = FINGER_OPEN_HALF,
                         other_halves: list[float] | None = None) -> bool:
    """Whether a hand (TCP pose in the unbroken object's frame, where it ends once the pieces are
    assembled) stays `margin` clear of the other pieces' points (same frame) at each of the `sweep`
    offsets (K, 3: where the hand is relative to them on the way in) and of the other hands (TCP poses)
    where they end. `finger_half`, `other_halves`: where the fingers are (closed on the pieces they
    hold; default open, which is wider than any hand holding a piece)."""
    for offset in sweep:
        X = hand.copy()
        X[:3, 3] = hand[:3, 3] + offset
        if any(points_in_hand((points - X[:3, 3]) @ X[:3, :3], margin, finger_half) for points in other_pieces):
            return False
    halves = other_halves or [FINGER_OPEN_HALF] * len(other_hands)
    return not any(hands_collide(hand, other, margin, (finger_half, half)) for other, half in zip(other_hands, halves))
