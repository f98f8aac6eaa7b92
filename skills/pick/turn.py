"""Turning a piece seam-down: when no grasp set lets the two hands meet (each hand runs into the other piece
or the other hand once assembled, whichever grasps are taken), the pieces lie so that no hand can come from
behind them. `pick` then picks one piece up, turns it about a horizontal axis until its seam faces the
table (or as far towards it as the hand allows), sets it down and plans again.

Why seam-down: a hand pushing its piece towards the other one must be behind it, on the side away from the
seam. A piece lying seam-up only offers grasps from the seam's side (approaches come from above); one lying
seam-down offers the top-down grasps, from behind. A fracture face is also the flattest side a piece has,
so a piece set down on it stays as it was put."""
from __future__ import annotations

from collections.abc import Callable, Generator
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from models.plan import AssemblyPlan
from perception.observation import Observation
from skills.context import SkillContext
from skills.geometry import translated, unit_or_zero
from skills.hand import HAND_CORNERS
from skills.pick.grasp_choice import Choice
from skills.pick.params import PickParams
from skills.pick.set_down import set_down

DOWN = np.array([0.0, 0.0, -1.0])
FRACTIONS = (1.0, 0.75, 0.5)  # of the turn, tried in turn until the arm reaches the pose
HAND_CLEARANCE_M = 0.01  # the hand stays this far above the table where it lets go
MAX_HAND_UP = 0.3  # the approach may point up by at most this much (z of the unit approach) after the turn


def seam_direction(plan: AssemblyPlan, arms: tuple[str, ...], arm: str, X_WP: np.ndarray) -> np.ndarray:
    """Where `arm`'s piece (at X_WP, its model frame) faces its seam, in the world: along the plan's
    disassembly direction d for the first arm's piece (the second piece lies at +d from it), against it
    for the second's."""
    d_object = plan.alignment[:3, :3].T @ plan.disassembly_dir
    sign = 1.0 if arm == arms[0] else -1.0
    return unit_or_zero(sign * (X_WP[:3, :3] @ d_object))


def seam_off_down_deg(seam_W: np.ndarray) -> float:
    """The angle between the seam's direction and straight down (degrees)."""
    return float(np.degrees(np.arccos(np.clip(seam_W @ DOWN, -1.0, 1.0))))


@dataclass(frozen=True)
class Placement:
    X_WG: np.ndarray  # the TCP where the hand lets go
    turn_deg: float  # how far the piece turns on the way
    seam_off_down_deg: float  # where its seam then faces, from straight down
    drop_m: float  # how far above the table the piece's lowest point is when the hand lets go


def _turns(seam_W: np.ndarray) -> list[np.ndarray]:
    """Rotation vectors of the turns that take `seam_W` to straight down: the shortest one after a turn
    about the seam itself by each of 12 angles (which way the piece faces about its seam is free)."""
    axis = np.cross(seam_W, DOWN)
    angle = np.radians(seam_off_down_deg(seam_W))
    if np.linalg.norm(axis) < 1e-6:
        axis = np.cross(seam_W, [1.0, 0.0, 0.0]) if angle > np.pi / 2 else np.zeros(3)
    shortest = Rotation.from_rotvec(unit_or_zero(axis) * angle)
    return [(shortest * Rotation.from_rotvec(seam_W * psi)).as_rotvec()
            for psi in np.radians(np.arange(0.0, 360.0, 30.0))]


def placements(X_WG: np.ndarray, X_WP: np.ndarray, points_P: np.ndarray, seam_W: np.ndarray, table_z: float,
               drop_m: float, max_drop_m: float, max_off_deg: float = 180.0) -> list[Placement]:
    """Where the hand (TCP at X_WG, holding the piece at X_WP whose shape is `points_P`, model frame) lets
    go to set the piece down seam-down, best first: the piece turned about its centre so that its seam
    faces down (`_turns`; or part of the way, `FRACTIONS`), its lowest point `drop_m` above the table,
    raised where the hand would come closer than `HAND_CLEARANCE_M` to the table, but never so far that
    the piece drops more than `max_drop_m`; the hand never pointing up; the seam then within `max_off_deg`
    of down (a piece set down further off tips back). Full turns before partial ones, then the lower drops,
    then the smaller turns."""
    points_W = points_P @ X_WP[:3, :3].T + X_WP[:3, 3]
    centre = points_W.mean(axis=0)
    out = []
    for fraction in FRACTIONS:
        for rotvec in _turns(seam_W):
            R = Rotation.from_rotvec(fraction * rotvec).as_matrix()
            X = np.eye(4)
            X[:3, :3] = R @ X_WG[:3, :3]
            X[:3, 3] = R @ (X_WG[:3, 3] - centre) + centre
            if X[2, 2] > MAX_HAND_UP:
                continue
            lowest = float(((points_W - centre) @ R.T + centre)[:, 2].min())
            X = translated(X, np.array([0.0, 0.0, table_z + drop_m - lowest]))
            hand_low = float((HAND_CORNERS @ X[:3, :3].T + X[:3, 3])[:, 2].min())
            raise_m = max(0.0, table_z + HAND_CLEARANCE_M - hand_low)
            off = seam_off_down_deg(R @ seam_W)
            if drop_m + raise_m > max_drop_m or off > max_off_deg:
                continue
            out.append(Placement(translated(X, np.array([0.0, 0.0, raise_m])),
                                 float(np.degrees(np.linalg.norm(fraction * rotvec))),
                                 off, drop_m + raise_m))
    return sorted(out, key=lambda pl: (round(pl.seam_off_down_deg / 15), round(pl.drop_m, 2), pl.turn_deg))


def turn_seam_down(ctx: SkillContext, p: PickParams, chosen: Choice, seen: Observation, X_WP: np.ndarray,
                   points_P: np.ndarray, seam_W: np.ndarray, q_start: np.ndarray,
                   gap_problem: Callable[[str, str], str | None]) -> Generator[None, None, str]:
    """Pick the piece with the one arm's grasp in `chosen`, turn it seam-down and set it down (`placements`),
    let go and go back to `q_start` (skills/pick/set_down.py). The piece counts as carried rigidly: the
    placements from a measured in-hand pose lost turns that had worked (the heuristic's seeds 3 and 5).
    Returns what happened, for the log and the attempt's reason."""
    part = next(iter(chosen.values()))[0].part

    def poses(X_now: np.ndarray, X_WP_now: np.ndarray) -> list[tuple[np.ndarray, str]]:
        return [(place.X_WG, f"turned {part!r} by {place.turn_deg:.0f} deg and set it down, its seam "
                             f"{place.seam_off_down_deg:.0f} deg from facing down")
                for place in placements(X_now, X_WP_now, points_P, seam_W, ctx.cfg.scene.table.top_z, p.turn_drop_m,
                                        p.turn_max_drop_m, p.turn_max_off_deg)]
    outcome, _ = yield from set_down(ctx, p, chosen, seen, X_WP, poses, q_start, gap_problem)
    return outcome
