"""The motions the skills compose, each a generator that yields once per control tick (skills/base.py):
IK within the joint limits, joint moves, the grippers, and guarded moves.

A guarded move is data, as franky's `Motion` + `Reaction`: the motion, and `Reaction`s whose condition,
asked every tick, ends it and says why. `move_until` goes to joint goals until a reaction fires
(`blocked`: the arm is held back by contact); `stream_tcp` streams Cartesian goals (the pushes of
`assemble` and `cap_close`) until a reaction fires (contact felt, the end of the line), then holds the
arms where they measurably are, so the joint impedance stops pushing."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Generator, Sequence

import numpy as np

from skills.until import Until
from skills.context import SkillContext, Wait
from skills.ports import IkTolerance

PRECISE_IK = IkTolerance(1e-4, np.radians(0.2))  # for the cap's sub-millimetre insertion
COMPLIANT_SPEED = 0.5  # velocity fraction of the goal that holds an arm where it is


def solve_ik_within_limits(ctx: SkillContext, arm: str, X: np.ndarray, seed: np.ndarray | None = None,
                           precise: bool = False) -> np.ndarray | None:
    """IK (the config's tolerances, or the precise ones) that also respects the trajectory generator's
    joint margin: a goal it would clamp is no goal."""
    q = ctx.solve_ik(arm, X, seed, PRECISE_IK if precise else None)
    limits = ctx.cfg.limits
    if q is None or np.any(q < limits.q_min()) or np.any(q > limits.q_max()):
        return None
    return q


def goals_for(ctx: SkillContext, targets: dict[str, np.ndarray],
              seeds: dict[str, np.ndarray] | None = None) -> dict[str, np.ndarray] | None:
    """Joint goals (`solve_ik_within_limits`) for every arm's TCP target, or None as soon as one arm has
    none: the arms after it are not solved (a target IK cannot reach costs it all its restarts)."""
    goals = {}
    for arm, X in targets.items():
        if (q := solve_ik_within_limits(ctx, arm, X, None if seeds is None else seeds[arm])) is None:
            return None
        goals[arm] = q
    return goals


def move_joints(ctx: SkillContext, goals: dict[str, np.ndarray], speed: float = 1.0, tol: float = 2e-3,
                accel: float | None = None) -> Wait:
    """Move the named arms to joint goals together (`speed`, `accel`: fractions of the velocity and
    acceleration limits); True once all have arrived within `tol` rad. False at once if a goal lies
    outside the joint range."""
    ok = all([ctx.set_goal(arm, q, speed, accel) for arm, q in goals.items()])
    if not ok:
        return False

    def arrived() -> bool:
        return all(ctx.arrived(arm, tol) for arm in goals)

    if not arrived():
        yield Until(arrived)
    return True


@dataclass(frozen=True)
class Reaction:
    """What ends a guarded move: `condition(elapsed_s)` is asked once per tick (`elapsed_s`: since the move
    began) and returns why the move must end, or "" while it may go on. A condition may keep state (a
    filter, how long a signal has lasted)."""

    condition: Callable[[float], str]


def first_reason(reactions: Sequence[Reaction], elapsed_s: float) -> str:
    """The reason of the first reaction whose condition holds (those after it are not asked), or ""."""
    for reaction in reactions:
        if why := reaction.condition(elapsed_s):
            return why
    return ""


def blocked(ctx: SkillContext, arms: Sequence[str], still_s: float = 0.3, settle_max_s: float = 1.5) -> Reaction:
    """The arms are held back (by contact): their trajectories are done but an arm has not arrived, and
    all have stopped moving for `still_s`, or `settle_max_s` has passed since the trajectories ended."""
    still_since = done_since = None

    def condition(_elapsed_s: float) -> str:
        nonlocal still_since, done_since
        done_since = (done_since if done_since is not None else ctx.time()) \
            if all(ctx.trajectory_done(arm) for arm in arms) else None
        if done_since is not None and ctx.time() - done_since > settle_max_s:
            return f"not arrived {settle_max_s:g} s after the trajectories ended"
        done = all(ctx.trajectory_done(arm) for arm in arms)
        resting = all(float(np.max(np.abs(ctx.state(arm).dq))) < 0.01 for arm in arms)
        still_since = (still_since if still_since is not None else ctx.time()) if done and resting else None
        if still_since is not None and ctx.time() - still_since >= still_s:
            return f"held back: at rest for {still_s:g} s short of the goal"
        return ""

    return Reaction(condition)


def move_until(ctx: SkillContext, goals: dict[str, np.ndarray], speed: float, reactions: Sequence[Reaction],
               accel: float | None = None, tol: float = 2e-3) -> Generator[None, None, str]:
    """Move to joint goals (`speed`, `accel` as for `move_joints`) until all arrive within `tol` rad ("")
    or a reaction ends the move (its reason; the goals stay set)."""
    if not all([ctx.set_goal(arm, q, speed, accel) for arm, q in goals.items()]):
        return "a joint goal outside the joint range"
    t0 = ctx.time()

    def ended() -> tuple[str] | None:
        """(why,) once the move is over: ("",) on arrival, else the first reaction's reason."""
        if all(ctx.arrived(arm, tol) for arm in goals):
            return ("",)
        why = first_reason(reactions, ctx.time() - t0)
        return (why,) if why else None

    end = ended() or (yield Until(ended))
    return end[0]


def move_until_blocked(ctx: SkillContext, goals: dict[str, np.ndarray], speed: float, still_s: float = 0.3,
                       settle_max_s: float = 1.5, accel: float | None = None) -> Wait:
    """True on arrival at the joint goals, False if a goal is out of range or the arms are `blocked`."""
    why = yield from move_until(ctx, goals, speed, [blocked(ctx, list(goals), still_s, settle_max_s)], accel)
    return why == ""


def stream_tcp(ctx: SkillContext, arms: Sequence[str], poses_at: Callable[[float], dict[str, np.ndarray]],
               replan_s: float, reactions: Sequence[Reaction], after_goals: Sequence[Reaction] = (),
               unreachable: Callable[[list[str], float], str] | None = None,
               precise: bool = False, accel: float | None = None) -> Generator[None, None, str]:
    """Stream TCP goals to the trajectory generator, which retargets online: every `replan_s`, IK for
    `poses_at(elapsed_s)` (each arm seeded by its previous goal, at first its measured joints) at full
    speed and `accel` x the acceleration and jerk limits (default: all of them; a held piece wants less). Each tick `reactions` are asked before the goals and `after_goals` after them; the first that
    holds ends the stream. An arm without an IK solution keeps its previous goal, or, with `unreachable`
    (stuck arms, elapsed_s -> reason), ends the stream. At the end the arms hold where they measurably
    are; returns the reason."""
    t0 = ctx.time()
    seeds = {arm: ctx.state(arm).q for arm in arms}
    next_goal_at = t0
    while True:
        now = ctx.time()
        if why := first_reason(reactions, now - t0):
            break
        if now >= next_goal_at:
            goals = {arm: solve_ik_within_limits(ctx, arm, X, seeds[arm], precise)
                     for arm, X in poses_at(now - t0).items()}
            stuck = [arm for arm, q in goals.items() if q is None]
            if stuck and unreachable is not None:
                why = unreachable(stuck, now - t0)
                break
            for arm, q in goals.items():
                if q is not None:
                    ctx.set_goal(arm, q, 1.0, accel)
                    seeds[arm] = q
            next_goal_at = now + replan_s
        if why := first_reason(after_goals, now - t0):
            break
        yield
    hold_where_measured(ctx, arms, accel)
    return why


def hold_where_measured(ctx: SkillContext, arms: Sequence[str], accel: float | None = None) -> None:
    """Compliant: each arm's goal becomes where it measurably is, so the joint impedance stops pushing
    (`accel` as for `move_joints`)."""
    for arm in arms:
        ctx.set_goal(arm, ctx.state(arm).q, COMPLIANT_SPEED, accel)


def move_grippers(ctx: SkillContext, goals: dict[str, tuple[float, float | None]], settle_s: float = 0.1,
                  timeout_s: float = 3.0) -> Wait:
    """Command widths (m) with force limits (N) and wait until the fingers stop: each width changes by
    less than 0.2 mm over `settle_s` (reached the width, or squeezing an object). False on timeout."""
    for arm, (width, force) in goals.items():
        ctx.set_gripper(arm, width, force)
    window = max(2, round(settle_s / ctx.period_s))
    history: list[list[float]] = []
    end = ctx.time() + timeout_s

    def settled() -> tuple[bool] | None:
        """Each tick: (True,) once the fingers have stopped, (False,) at the timeout."""
        history.append([ctx.state(a).gripper_width for a in goals])
        if len(history) > window:
            history.pop(0)
            if np.all(np.ptp(np.asarray(history), axis=0) < 2e-4):
                return (True,)
        return None if ctx.time() < end else (False,)

    if not ctx.time() < end:
        return False
    outcome = yield Until(settled)
    return outcome[0]


def close_grippers(ctx: SkillContext, forces_n: dict[str, float], max_s: float = 1.0) -> Generator[None, None, None]:
    """Close each arm's fingers with its force limit; done when all fingers stop, or after `max_s` (a
    squeezed piece can keep the fingers trembling above any speed threshold)."""
    t0 = ctx.time()
    for arm, force in forces_n.items():
        ctx.set_gripper(arm, 0.0, force)
    yield from ctx.wait(max_s, until=lambda: ctx.time() > t0 + 0.15 and
                        all(abs(ctx.state(a).gripper_speed) < 5e-3 for a in forces_n))
