"""Picking a piece up and setting it down elsewhere before the assembly (a turn seam-down,
skills/pick/turn.py; a piece set down for the table to hold, skills/pick/rest.py): the grasp, the lift,
the first set-down pose the arm reaches, letting go, and back to the start pose."""
from __future__ import annotations

from collections.abc import Callable, Generator

import numpy as np

from hw.panda import limits as panda
from perception.observation import Observation
from skills.context import SkillContext
from skills.geometry import inverse, pose_error, translated
from skills.motion import close_grippers, move_grippers, move_until_blocked, solve_ik_within_limits
from skills.pick.approach import approach
from skills.pick.grasp_choice import Choice, into_table
from skills.pick.params import PickParams

# Where the hand may let go: (TCP pose at the hand holding the piece at X_WP) -> the TCP poses where
# it lets go, best first, each with what it did to the piece (for the log).
SetDownPoses = Callable[[np.ndarray, np.ndarray], list[tuple[np.ndarray, str]]]
CORRECT_M, CORRECT_DEG = 0.005, 5.0  # a piece hanging further off its set-down pose is set down again from there
# Where the held piece lies now, measured: (arm, its pose carried with the hand since the grasp) -> its pose.
HeldPose = Callable[[str, np.ndarray], np.ndarray]


def set_down(ctx: SkillContext, p: PickParams, chosen: Choice, seen: Observation, X_WP: np.ndarray,
             poses: SetDownPoses, q_start: np.ndarray, gap_problem: Callable[[str, str], str | None],
             held: HeldPose | None = None) -> Generator[None, None, tuple[str, bool]]:
    """Pick the piece (at X_WP, its model frame) with the one arm's grasp in `chosen` (its joint goals as
    `choose_grasps` found them; `seen`: the view they were planned from, skills/pick/approach.py), lift it
    `turn_lift_m`, measure where the piece hangs in the hand (`held`, None: carried rigidly; a friction grasp
    lets it turn on the lift, by up to 45 deg on a rim grasp, and set down as it hangs it topples), set it down
    at the first of `poses` (at most `turn_poses` of them) the arm reaches from above without going into the
    table (`into_table`), let go and go back to `q_start`.
    `gap_problem(arm, when)`: pick's grasp check (what is wrong with the finger gap, None if it holds).
    Returns (what happened, for the log and the attempt's reason; whether the piece was set down where
    asked)."""
    (arm, (grasp, q_pre, q_grasp, _)), = chosen.items()
    if why := (yield from approach(ctx, p, chosen, seen, {arm: q_start})):
        return why, False
    X_hand = ctx.tcp_pose(arm)
    in_hand = inverse(X_hand) @ X_WP
    yield from close_grippers(ctx, {arm: p.grasp_force_n})
    if (why := gap_problem(arm, "closing")) is not None:
        ctx.set_gripper(arm, panda.GRIPPER_WIDTH_MAX)
        yield from move_until_blocked(ctx, {arm: q_pre}, p.speed)
        yield from move_until_blocked(ctx, {arm: q_start}, p.speed)
        return why, False
    lifted = translated(X_hand, np.array([0.0, 0.0, p.turn_lift_m]))
    q_lift = solve_ik_within_limits(ctx, arm, lifted, q_grasp)
    if q_lift is not None:
        yield from move_until_blocked(ctx, {arm: q_lift}, p.lift_speed, accel=p.lift_accel)
    seed = q_lift if q_lift is not None else q_grasp
    if held is not None:
        yield from ctx.wait(p.settle_s)  # the piece stops swinging in the grip
    X_now = ctx.tcp_pose(arm)
    X_WP_now = X_now @ in_hand if held is None else held(arm, X_now @ in_hand)
    goal = None
    for k, (X_WG, what) in enumerate(poses(X_now, X_WP_now)[:p.turn_poses]):
        above = translated(X_WG, np.array([0.0, 0.0, p.turn_lift_m / 2]))
        q_above = solve_ik_within_limits(ctx, arm, above, seed)
        q_place = None if q_above is None else solve_ik_within_limits(ctx, arm, X_WG, q_above)
        if q_place is not None and not into_table(ctx, arm, q_place):
            goal = (k, what, q_above, q_place)
            break
    if goal is None:
        yield from move_until_blocked(ctx, {arm: q_grasp}, p.lift_speed, accel=p.lift_accel)
        outcome = f"no set-down pose for {grasp.part!r} that {arm} reaches; put back"
    else:
        k, outcome, q_above, q_place = goal
        yield from move_until_blocked(ctx, {arm: q_above}, p.lift_speed, accel=p.lift_accel)
        yield from move_until_blocked(ctx, {arm: q_place}, p.approach_speed, accel=p.lift_accel)
        if held is not None:
            yield from _corrected(ctx, p, arm, k, poses, held, inverse(X_now) @ X_WP_now, q_place)
    yield from move_grippers(ctx, {arm: (panda.GRIPPER_WIDTH_MAX, None)})
    back = translated(ctx.tcp_pose(arm), -p.pregrasp_m * ctx.tcp_pose(arm)[:3, 2])
    q_back = solve_ik_within_limits(ctx, arm, back, ctx.state(arm).q)
    if q_back is not None:
        yield from move_until_blocked(ctx, {arm: q_back}, p.approach_speed)
    yield from move_until_blocked(ctx, {arm: q_start}, p.speed)
    return outcome, goal is not None


def _corrected(ctx: SkillContext, p: PickParams, arm: str, k: int, poses: SetDownPoses, held: HeldPose,
               in_hand: np.ndarray, q_place: np.ndarray) -> Generator[None, None, None]:
    """Just above the table, before letting go: measure the piece again (a piece held far from its centre
    of mass swings in the grip on the way down, a tall one by 30 deg) and, where it hangs more than
    `CORRECT_DEG` / `CORRECT_M` off the pose the hand was sent to for it, move the hand to the set-down
    pose `k` of `poses` for where it hangs now, slowly."""
    yield from ctx.wait(p.settle_s)
    X_now = ctx.tcp_pose(arm)
    X_WP = held(arm, X_now @ in_hand)
    dp, dq = pose_error(X_WP, X_now @ in_hand)
    if dp <= CORRECT_M and dq <= CORRECT_DEG:
        return
    options = poses(X_now, X_WP)
    q = solve_ik_within_limits(ctx, arm, options[k][0], q_place) if k < len(options) else None
    if q is not None and not into_table(ctx, arm, q):  # a piece hanging far off: its pose may put the hand low
        yield from move_until_blocked(ctx, {arm: q}, p.approach_speed, accel=p.lift_accel)
