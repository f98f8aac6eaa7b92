"""The way to a grasp, shared by `pick` and its turn seam-down (skills/pick/turn.py): open the fingers as
wide as each grasp needs, go to the hover and the pre-grasp poses (backing off to the start pose when held
back on the way: a hand on a piece), then approach the grasp poses slowly.

The way to the hover pose is a joint-space motion between two IK solutions, and it can sweep the arm
through the pieces it is about to pick (oracle seed 8: from the start pose the hand dipped 36 cm, knocked
a standing piece 12 cm across the table, and the grasp after it reached no alignment pose). That motion is
sampled as the carry's are (skills/align/carry.py) against the pieces as the plan saw them; where the arm
or its open hand comes within `CLEAR_OF_PIECES_M` of them, it goes by a via point above the hover pose."""
from __future__ import annotations

from collections.abc import Generator

import numpy as np

from perception.observation import Observation
from skills.align.carry import joint_line
from skills.arm_clearance import arm_touches, chain_segments
from skills.context import SkillContext
from skills.geometry import translated
from skills.hand import pregrasp_width
from skills.motion import blocked, move_grippers, move_until, move_until_blocked, solve_ik_within_limits
from skills.pick.grasp_choice import Choice
from skills.pick.params import PickParams

CLEAR_OF_PIECES_M = 0.005
VIA_RISES_M = (0.15, 0.3)  # via points tried this far above the hover pose


def opening_widths(seen: Observation, chosen: Choice) -> dict[str, float]:
    """arm -> how far to open for its grasp (`pregrasp_width` of its piece's points as `seen`)."""
    return {arm: pregrasp_width((seen.parts[c[0].part].points - c[0].X_WG[:3, 3]) @ c[0].X_WG[:3, :3])
            for arm, c in chosen.items()}


def approach(ctx: SkillContext, p: PickParams, chosen: Choice, seen: Observation,
             start: dict[str, np.ndarray]) -> Generator[None, None, str]:
    """Bring the arms of `chosen` to their grasp poses, fingers open as the pieces `seen` (the plan's view)
    need. Returns why they went back to `start` instead ("" once at the grasp poses, or held back just
    before them: they close there)."""
    arms = list(chosen)
    widths = opening_widths(seen, chosen)
    pieces = np.vstack([cloud.points for cloud in seen.parts.values()] or [np.zeros((0, 3))])
    vias = {arm: via_above_hover(ctx, arm, ctx.state(arm).q, c[3], pieces, widths[arm] / 2)
            for arm, c in chosen.items()}
    legs = [({arm: c[3] if vias[arm] is None else vias[arm] for arm, c in chosen.items()}, "via")] \
        if any(q is not None for q in vias.values()) else []
    for arm in (arm for arm, q in vias.items() if q is not None):
        ctx.log(f"pick: {arm} goes by a via point above the hover pose (the way there passes a piece)")
    legs += [({arm: c[3] for arm, c in chosen.items()}, "hover"),
             ({arm: c[1] for arm, c in chosen.items()}, "pre-grasp")]
    yield from move_grippers(ctx, {arm: (widths[arm], None) for arm in arms})
    for goals, name in legs:
        why = yield from move_until(ctx, goals, p.speed, [blocked(ctx, arms)])
        if why:
            yield from move_until_blocked(ctx, start, p.speed)
            return f"on the way to the {name} pose: {why}"
    if not (yield from move_until_blocked(ctx, {arm: c[2] for arm, c in chosen.items()}, p.approach_speed)):
        ctx.log("pick: the approach was blocked before the grasp pose; closing there", "WARN")
    return ""


def passes_pieces(ctx: SkillContext, arm: str, q0: np.ndarray, q1: np.ndarray, pieces: np.ndarray,
                  finger_half: float) -> bool:
    """Whether the joint-space motion q0 -> q1 brings the arm's capsules or its hand (fingers `finger_half`
    from the TCP) within `CLEAR_OF_PIECES_M` of `pieces` (world points) between its ends."""
    kinematics = ctx.kinematics
    for q in joint_line(q0, q1)[1:-1]:
        if arm_touches(pieces, chain_segments(kinematics.link_poses(arm, q)), kinematics.tcp_pose(arm, q),
                       CLEAR_OF_PIECES_M, finger_half):
            return True
    return False


def via_above_hover(ctx: SkillContext, arm: str, q0: np.ndarray, q_hover: np.ndarray, pieces: np.ndarray,
                    finger_half: float) -> np.ndarray | None:
    """Joints of a via point `VIA_RISES_M` above the hover pose by which the way from q0 to `q_hover` keeps
    clear of `pieces` (`passes_pieces`); None where the direct way does, or no via point found does."""
    if len(pieces) == 0 or not passes_pieces(ctx, arm, q0, q_hover, pieces, finger_half):
        return None
    X_hover = ctx.kinematics.tcp_pose(arm, q_hover)
    for rise in VIA_RISES_M:
        for seed in (q_hover, q0):
            q = solve_ik_within_limits(ctx, arm, translated(X_hover, np.array([0.0, 0.0, rise])), seed)
            if q is not None and not passes_pieces(ctx, arm, q0, q, pieces, finger_half) and \
                    not passes_pieces(ctx, arm, q, q_hover, pieces, finger_half):
                return q
    return None
