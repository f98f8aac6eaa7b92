"""Which alignment poses the arms reach: the planned one, turned about the disassembly direction (which
keeps the seams facing along the line between the robots) and moved, in the order `align` tries them; and
whether a set of grasps can reach any of them before the first motion (`pick` asks, so that a piece is not
picked up with a grasp from which no alignment pose can be reached)."""
from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from skills.align.carry import DIP_TOLERANCE_M, TABLE_CLEARANCE_M, lowest_at
from skills.align.targets import gripper_targets, piece_targets
from skills.arm_clearance import chain_segments, clash, lowest_link_z
from skills.context import SkillContext
from skills.geometry import translated, turned_about
from skills.hand import FINGER_OPEN_HALF, held_finger_half
from skills.motion import goals_for

ROLLS_DEG = (0, 30, -30, 60, -60, 90, -90, 120, -120, 150, -150, 180)
SHIFTS_M = ((0.0, 0.0, 0.0), (0.0, 0.0, -0.08), (0.1, 0.0, 0.0), (0.1, 0.0, -0.08), (0.0, 0.0, 0.08),
            (-0.1, 0.0, 0.0), (0.1, 0.0, 0.08), (0.2, 0.0, 0.0))  # the pose moved, if unreachable
PICK_SHIFTS = 2  # `pick` checks the first shifts only: an IK search over all 96 poses per grasp set is slow
# With a piece resting on the table, how far into it the other's hand or piece may go at an alignment pose
# (the pieces' registered shapes are a few millimetres off, and the table stops a hand that touches it).
INTO_TABLE_M = 0.015


def alignment_poses(planned: np.ndarray, direction: np.ndarray, shifts=SHIFTS_M, fixed: bool = False
                    ) -> Iterator[tuple[np.ndarray, float]]:
    """(M, roll in deg): the planned alignment pose turned about `direction` by each of `ROLLS_DEG`, at
    each of `shifts` in turn; the planned one alone where it is `fixed` (a piece the table holds is M)."""
    if fixed:
        yield planned, 0.0
        return
    for offset in shifts:
        for roll in ROLLS_DEG:
            yield translated(turned_about(planned, direction, np.radians(roll)), np.asarray(offset)), roll


def goals_at(ctx: SkillContext, M: np.ndarray, direction: np.ndarray, gap: float, in_hand: dict[str, np.ndarray],
             seeds: dict[str, np.ndarray] | None = None) -> dict[str, np.ndarray] | None:
    """Joint goals that put the held pieces (X_G_P per arm) `gap` from assembled at M, or None if an arm
    cannot reach its pose."""
    targets = gripper_targets(piece_targets(M, direction, gap, ctx.arms, ctx.task.resting), in_hand)
    return goals_for(ctx, targets, seeds)


def clash_at(ctx: SkillContext, M: np.ndarray, direction: np.ndarray, goals: dict[str, np.ndarray], gap: float,
             clearance: float, finger_halves: dict[str, float] | None = None) -> str | None:
    """What meets with the arms at `goals`, the pieces `gap` from assembled at M (skills/arm_clearance.py;
    None: all clear by `clearance`). `finger_halves`: arm -> where its fingers hold its piece (default open).
    An arm whose piece the table holds is where it stands now, its piece at M."""
    pieces = piece_targets(M, direction, gap, ctx.arms, ctx.task.resting)
    held = {arm: piece_points(ctx, arm, X) for arm, X in pieces.items()}
    standing = {arm: ctx.state(arm).q for arm in ctx.task.resting if arm not in goals}
    links = {arm: ctx.kinematics.link_poses(arm, q) for arm, q in {**goals, **standing}.items()}
    table = ctx.cfg.scene.table.top_z
    for arm, poses in links.items():
        if lowest_link_z(poses) < table + clearance:
            return f"the arm {arm} meets the table"
    segments = {arm: chain_segments(poses) for arm, poses in links.items()}
    tcps = {arm: ctx.kinematics.tcp_pose(arm, q) for arm, q in {**goals, **standing}.items()}
    return clash(segments, tcps, held, clearance, finger_halves)


def clear_of_table(ctx: SkillContext, goals: dict[str, np.ndarray], in_hand: dict[str, np.ndarray],
                   finger_halves: dict[str, float]) -> bool:
    """Whether each arm at `goals`, its hand (fingers where they hold) and its piece (X_G_P in `in_hand`)
    stay off the table: as far above it as `align`'s carry asks at a motion's end (skills/align/carry.py)
    where both pieces are held; where one rests on the table, the other's assembled pose may reach down to
    the table with it, so only a pose that goes `INTO_TABLE_M` into it is out (the oracle's seed 31: the one
    pose above a piece on the table had the held piece 14 cm below the table top)."""
    top = ctx.cfg.scene.table.top_z
    floor = top - INTO_TABLE_M if ctx.task.resting else top + TABLE_CLEARANCE_M - DIP_TOLERANCE_M
    return all(lowest_at(ctx, arm, q, piece_points(ctx, arm, in_hand[arm]), finger_halves[arm]) >= floor
               for arm, q in goals.items())


def piece_points(ctx: SkillContext, arm: str, X: np.ndarray) -> np.ndarray:
    """Every 4th point of the imaginary shape of the piece `arm` holds, placed at X (none if it has no shape)."""
    shape, part = ctx.task.imaginary_points, ctx.task.parts[arm]
    return (shape[part][::4] @ X[:3, :3].T + X[:3, 3]) if part in shape else np.zeros((0, 3))


def finger_half(ctx: SkillContext, arm: str, X_GP: np.ndarray) -> float:
    """Where `arm`'s fingers hold its piece (X_G_P: the piece in the hand): measured on a held one, else
    where they stop on the piece's shape; open when neither is known."""
    if arm in ctx.task.grasped:
        return ctx.state(arm).gripper_width / 2
    shape = ctx.task.imaginary_points.get(ctx.task.parts.get(arm))
    return FINGER_OPEN_HALF if shape is None else held_finger_half(shape @ X_GP[:3, :3].T + X_GP[:3, 3])


def fingers_on_pieces(ctx: SkillContext, in_hand: dict[str, np.ndarray]) -> dict[str, float]:
    """arm -> where its fingers hold its piece (`clash_at`'s finger_halves; `finger_half` of each)."""
    return {arm: finger_half(ctx, arm, X_GP) for arm, X_GP in in_hand.items()}


# How well a set of grasps aligns at an alignment pose (`fit_at`), best first: nothing meets at the gap or
# assembled, with WIDE_M to spare, or with the clearance asked; nothing meets at the gap (with WIDE_M to
# spare, or the clearance) but something does once assembled, which stops the push short; something meets
# at the gap already (the push stops at once); not reached at both.
CLEAR_WIDE, CLEAR, CLEAR_AT_GAP_WIDE, CLEAR_AT_GAP, MEETS, UNREACHABLE = 5, 4, 3, 2, 1, 0
FITS = (CLEAR_WIDE, CLEAR, CLEAR_AT_GAP_WIDE, CLEAR_AT_GAP, MEETS, UNREACHABLE)
# A clearance to spare: a piece that turns a few degrees in the hand after the check (on the lift, on the
# carry) moves a hand 10 cm from the fingers by a centimetre or two.
WIDE_M = 0.02


def fit_at(ctx: SkillContext, M: np.ndarray, direction: np.ndarray, gap: float, at_gap: dict[str, np.ndarray],
           assembled: dict[str, np.ndarray], clearance: float, finger_halves: dict[str, float] | None
           ) -> tuple[int, str | None]:
    """(how well it fits: one of FITS but UNREACHABLE, what meets where: None if nothing) at one alignment
    pose both arms reach (`at_gap`, `assembled`: the joint goals there; `clash_at`)."""
    def clear(goals: dict[str, np.ndarray], at: float, margin: float) -> str | None:
        return clash_at(ctx, M, direction, goals, at, margin, finger_halves)

    wide = max(clearance, WIDE_M)
    gap_wide = clear(at_gap, gap, wide) is None
    if not gap_wide and (why := clear(at_gap, gap, clearance)) is not None:
        return MEETS, f"{why} at the gap"
    if clear(assembled, 0.0, wide) is None:
        return (CLEAR_WIDE if gap_wide else CLEAR), None
    if (why := clear(assembled, 0.0, clearance)) is None:
        return CLEAR, None
    return (CLEAR_AT_GAP_WIDE if gap_wide else CLEAR_AT_GAP), f"{why} once assembled"


def alignment_fit(ctx: SkillContext, planned: np.ndarray, direction: np.ndarray, gap: float,
                  in_hand: dict[str, np.ndarray], clearance: float,
                  finger_halves: dict[str, float] | None = None) -> int:
    """How well the pieces, held as `in_hand` says, can be aligned at some alignment pose (of the first
    `PICK_SHIFTS` shifts): the best `fit_at` over the poses where both arms reach the pieces' poses at
    the gap and assembled with their hands and pieces off the table (`clear_of_table`), else UNREACHABLE."""
    fit = UNREACHABLE
    halves = finger_halves or fingers_on_pieces(ctx, in_hand)
    for M, _ in alignment_poses(planned, direction, SHIFTS_M[:PICK_SHIFTS], fixed=bool(ctx.task.resting)):
        at_gap = goals_at(ctx, M, direction, gap, in_hand)
        if at_gap is None or not clear_of_table(ctx, at_gap, in_hand, halves):
            continue
        assembled = goals_at(ctx, M, direction, 0.0, in_hand, at_gap)
        if assembled is None or not clear_of_table(ctx, assembled, in_hand, halves):
            continue
        fit = max(fit, fit_at(ctx, M, direction, gap, at_gap, assembled, clearance, finger_halves)[0])
        if fit == CLEAR_WIDE:
            break
    return fit
