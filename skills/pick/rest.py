"""Setting a piece down for the table to hold. The bottom piece of an upright object broken across lies
seam-up: every grasp of it comes from its seam's side (approaches come from above), so a hand on it sits
where the other piece comes in, whichever grasp it takes, and the pieces cannot meet in the air. The table
holds that piece instead: `pick` sets it down, as it lies, where the other arm reaches it well, lets go, and
the other arm brings its piece down onto it (`align` and `assemble` move that arm alone, the alignment pose
M being where the piece on the table lies; skills/task_state.TaskState.resting).

Where it goes (a spot: a site on the table and a turn about the vertical) is chosen before the first
motion: the first spot, in `rest_spots`' order, where the arm sets the piece down and the other arm, with
one of its grasps that clear the pieces, reaches both the alignment pose above it and the assembled pose
(`reached_spots`). Where there is none, the piece is not set down."""
from __future__ import annotations

from collections.abc import Callable

import numpy as np

from models.plan import AssemblyPlan
from skills.align.targets import direction_at, piece_targets
from skills.context import SkillContext
from skills.geometry import inverse, rotation_about, translated, unit
from skills.motion import solve_ik_within_limits
from skills.pick.grasp_choice import ONTO_CHECKS, Clearance, flipped, reach_grasp
from skills.pick.params import PickParams

YAWS_DEG = tuple(range(-180, 180, 30))  # turns about the vertical tried
LEVEL = 0.2  # a seam whose horizontal part is shorter than this (of its unit length) faces up: no turn preferred
# Sites tried, from the first (`rest_xy`, default the table's centre): (towards the other arm's base, across) m.
SITE_SHIFTS_M = ((0.0, 0.0), (0.1, 0.0), (0.0, 0.1), (0.0, -0.1), (0.2, 0.0))
SPOTS = 3  # spots kept for the set-down (the arm takes the first it reaches with the piece lifted)

Spot = tuple[np.ndarray, int]  # (site xy, turn about the vertical in deg)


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


def rest_spots(seam_W: np.ndarray, first_xy: np.ndarray, towards_xy: np.ndarray) -> list[Spot]:
    """Every spot, in the order to try them: the sites of `SITE_SHIFTS_M` from `first_xy` (along the line
    towards `towards_xy`, the other arm's base, and across it), at each its turns in `rest_yaws`' order."""
    first = np.asarray(first_xy, dtype=float)
    along = unit(np.asarray(towards_xy, dtype=float) - first)
    across = np.array([-along[1], along[0]])
    sites = [first + a * along + c * across for a, c in SITE_SHIFTS_M]
    return [(site, yaw) for site in sites for yaw in rest_yaws(seam_W, site, towards_xy)]


def rest_pose(X_WP: np.ndarray, points_P: np.ndarray, spot: Spot, table_z: float, drop_m: float) -> np.ndarray:
    """Where a piece at X_WP (its model frame; `points_P` its shape) lies set down at `spot`: as it lies now,
    turned about the vertical through its centre, that centre over the site, its lowest point `drop_m` above
    the table."""
    site, yaw = spot
    points_W = points_P @ X_WP[:3, :3].T + X_WP[:3, 3]
    centre = points_W.mean(axis=0)
    R = rotation_about(np.array([0.0, 0.0, 1.0]), np.radians(yaw))
    X = np.eye(4)
    X[:3, :3] = R @ X_WP[:3, :3]
    X[:3, 3] = R @ (X_WP[:3, 3] - centre) + centre
    X[:2, 3] += np.asarray(site, dtype=float) - centre[:2]
    X[2, 3] += table_z + drop_m - float(points_W[:, 2].min())  # a turn about the vertical keeps the heights
    return X


def rest_poses(X_WG: np.ndarray, X_WP: np.ndarray, points_P: np.ndarray, spots: list[Spot], table_z: float,
               drop_m: float, lay: np.ndarray | None = None) -> list[tuple[np.ndarray, str]]:
    """Where the hand (TCP at X_WG, holding the piece at X_WP) lets go to set the piece down at each of
    `spots` in turn, as it lay at `lay` (default X_WP: as it is now; `rest_pose`: the piece upright again
    where it turned in the hand); each with what it does."""
    lay = X_WP if lay is None else lay
    return [(rest_pose(lay, points_P, spot, table_z, drop_m) @ inverse(X_WP) @ X_WG,
             f"set it down at ({spot[0][0]:.2f}, {spot[0][1]:.2f}) m, turned {spot[1]} deg about the vertical, "
             "for the table to hold") for spot in spots]


def reached_spots(ctx: SkillContext, p: PickParams, plan: AssemblyPlan, arm: str, chosen: tuple,
                  poses: dict[str, np.ndarray], spots: list[Spot]) -> list[Spot]:
    """The first `SPOTS` of `spots` where `arm`, with its chosen grasp (grasp, q_pre, q_grasp, q_hover:
    `choose_grasps`), sets its piece down from above and the other arm reaches onto it there (`onto`).
    `poses`: where the pieces lie now."""
    grasp, _, q_grasp, _ = chosen
    X_WP = poses[ctx.task.parts[arm]]
    reaches = onto(ctx, p, plan, arm, poses)
    found = []
    for spot in spots:
        X_rest = rest_pose(X_WP, ctx.task.imaginary_points[ctx.task.parts[arm]], spot, ctx.cfg.scene.table.top_z,
                           p.turn_drop_m)
        hand = X_rest @ inverse(X_WP) @ grasp.X_WG
        q_above = solve_ik_within_limits(ctx, arm, translated(hand, np.array([0.0, 0.0, p.turn_lift_m / 2])), q_grasp)
        if q_above is None or solve_ik_within_limits(ctx, arm, hand, q_above) is None or not reaches(X_rest):
            continue
        found.append(spot)
        if len(found) >= SPOTS:
            break
    return found


def onto(ctx: SkillContext, p: PickParams, plan: AssemblyPlan, arm: str, poses: dict[str, np.ndarray]
         ) -> Callable[[np.ndarray], bool]:
    """Whether, with `arm`'s piece lying at a given pose (its model frame), the other arm, holding its piece
    (lying at `poses`) with one of its first `ONTO_CHECKS` candidates that clear the pieces and that it
    reaches, reaches the pose the whole 2 `alignment_gap_m` above it and the assembled pose (IK only: what
    meets there, `align` weighs)."""
    other = next(a for a in ctx.arms if a != arm)
    room = Clearance(ctx, poses)
    options = [g for planned in plan.candidates.get(other) or [plan.grasps[other]] for g in (planned, flipped(planned))]
    options = [g for k, g in enumerate(options) if room.of_pieces((other, k), other, g.X_WG, g.part)][:ONTO_CHECKS]
    in_hand = [inverse(g.X_WG) @ poses[ctx.task.parts[other]] for g in options]
    grasp_reached: dict[int, bool] = {}
    direction = unit(plan.disassembly_dir)

    def reaches(X_rest: np.ndarray) -> bool:
        d = direction_at(plan.alignment, direction, X_rest)
        above = piece_targets(X_rest, d, p.alignment_gap_m, ctx.arms, (arm,))[other]
        for k, X_GP in enumerate(in_hand):
            q = solve_ik_within_limits(ctx, other, above @ inverse(X_GP))
            if q is None or solve_ik_within_limits(ctx, other, X_rest @ inverse(X_GP), q) is None:
                continue
            if k not in grasp_reached:
                grasp_reached[k] = reach_grasp(ctx, p, other, options[k]) is not None
            if grasp_reached[k]:
                return True
        return False
    return reaches
