"""`align`: carry both held pieces to the alignment poses: the assembled object at the plan's alignment
pose M, each piece moved `gap_m` back along the disassembly direction (piece 1 by -gap, piece 2 by +gap),
so the seams face each other across a gap.

Each gripper's target follows paper eq. 2 from the pose of the piece in the hand, measured after the
grasp, not from the pose the grasp was planned for: g_align = (T(+-gap d) M) X_G_P^-1, where X_G_P is the
piece's model frame in the gripper frame. `heuristic`/`service` measure it with the camera (ICP of the
piece's imaginary-shape part onto its observed cloud, seeded by the latest measurement, at first the
registration on the table, carried through the measured hand motion, and searched for around that pose
when the residual says the piece slipped); `oracle` reads it from the simulator. If the poses cannot be
reached, the assembled object is turned about the disassembly direction (which keeps the seams facing
along the line between the robots), then also moved lower, higher, further from or nearer to the arms'
bases, until both arms have IK solutions, there and at the assembled pose, with the arms, the hands and
each arm and the other piece clear of each other at both, and no arm's links down in the table
(skills/arm_clearance.py). Failing that, the pose reached at both that fits best; else the first reached
at the gap with nothing meeting there, else the first reached at the gap (`assemble` then goes along the
line as far as the arms reach). A pose is left out where a motion on the way there would take an arm, its
hand or its piece down to the table (skills/align/carry.py); where that leaves no pose, the hands go up 5 or
10 cm first, across above the standoff, and down to it. The pieces are carried first to `standoff_m`
further apart, then together along the line, so the two arms' joint-space motions do not sweep a hand
through the other piece.

A held piece turns in the hand while it is carried (friction grasps, no locking: the accelerations of the
carry turn it about the fingers' line by tens of degrees on a rim grasp). So after the carry the in-hand
pose is measured again and, while the piece's pose misses its target by more than `correct_m` /
`correct_deg`, the gripper goes to the target eq. 2 gives for the new in-hand pose (slowly, so the
correction does not turn it again), up to `corrections` times. `assemble` starts from the last
measurement. A piece still more than `max_miss_m` off its target then fails the alignment: an arm was held
back (the hands or the arms meet at the gap), and the push along the line cannot close an offset across it.

Where `pick` set a piece down for the table to hold (skills/pick/rest.py), M is where that piece lies (it
stays there) and only the other arm moves: its piece goes the whole 2 gap_m above the seam, along the
direction turned with the piece on the table."""
from __future__ import annotations

from typing import Annotated, ClassVar, Generator, Literal, NamedTuple

import numpy as np
from pydantic import Field

from models.planner import PlanningError
from skills.align.carry import first_dip
from skills.align.draw import log_alignment
from skills.align.reach import (CLEAR, CLEAR_AT_GAP, CLEAR_WIDE, ROLLS_DEG, SHIFTS_M, UNREACHABLE, alignment_poses,
                                clash_at, fingers_on_pieces, fit_at, goals_at, piece_points)
from skills.align.targets import direction_at, gripper_targets, piece_targets
from skills.base import Result, Run, Skill, SkillParams
from skills.geometry import pose_error, translated
from skills.motion import goals_for, move_until_blocked
from skills.task_state import Alignment


# Where every way to every alignment pose dips to the table: the hands go up this much first (the lower first).
RISES_M = (0.05, 0.1)


class Found(NamedTuple):
    """An alignment pose found, per arm where a dict."""

    M: np.ndarray
    roll: float  # deg about the disassembly direction
    targets: dict[str, np.ndarray]  # the grippers' poses
    goals: dict[str, np.ndarray]  # the arms' joints there
    path: list[dict[str, np.ndarray]]  # the joint goals to carry the pieces through: the standoff, if any, `goals`


class AlignParams(SkillParams):
    gap_m: Annotated[float, Field(ge=0.0, le=0.3)] = 0.05
    # Where something meets at every alignment pose `gap_m` apart (two hands holding near the seams), the
    # pieces are held this much further apart, the first of these at which nothing meets: carried into
    # each other's way the hands knock the pieces in the grip (a piece then turned 30-60 deg in the hand,
    # and was lost while correcting), where the push from further away stops at the first contact.
    wider_gaps_m: tuple[Annotated[float, Field(gt=0.0, le=0.3)], ...] = (0.1, 0.15)
    clearance_m: Annotated[float, Field(ge=0.0, le=0.05)] = 0.005  # arms, hands and the other piece keep this apart
    standoff_m: Annotated[float, Field(ge=0.0, le=0.3)] = 0.1  # carried first this much further apart (0: straight there)
    speed: Annotated[float, Field(gt=0.0, le=1.0)] = 0.5
    # A fraction of the acceleration and jerk limits for every motion with the pieces in hand: a friction
    # grasp turns under the carry's accelerations (at the default sqrt(speed) pieces swung 20-45 deg).
    carry_accel: Annotated[float, Field(gt=0.0, le=1.0)] = 0.15
    settle_s: Annotated[float, Field(ge=0.0, le=2.0)] = 0.2
    max_icp_rms_m: Annotated[float, Field(gt=0.0, le=0.05)] = 0.006
    corrections: Annotated[int, Field(ge=0, le=10)] = 3
    correction_speed: Annotated[float, Field(gt=0.0, le=1.0)] = 0.3
    correct_m: Annotated[float, Field(gt=0.0, le=0.05)] = 0.003
    correct_deg: Annotated[float, Field(gt=0.0, le=30.0)] = 2.0
    # A piece still this far from its target at the last measurement fails the alignment: an arm was held
    # back (hands or arms meeting at the gap), and the push along the line cannot close what is off across
    # it (over 100 episodes each, every assembled one was within 4 mm (heuristic) and 25 mm (oracle); 12 of
    # the heuristic's 30 and 16 of the oracle's 36 pushed in short were further off than this).
    max_miss_m: Annotated[float, Field(gt=0.0, le=0.2)] = 0.03
    # heuristic/service: the in-hand pose from ICP on the camera's view of the held piece ("camera"), or
    # from the registration on the table carried through the hand's motion since the grasp ("grasp",
    # paper eq. 2 with a rigid grasp; blind to slip, but not fooled by a near-symmetric piece's partial view).
    in_hand_from: Literal["camera", "grasp"] = "camera"


class AlignSkill(Skill):
    skill = "align"
    impl: ClassVar[str] = ""
    Params = AlignParams

    def measure_in_hand(self, parts: dict[str, str]) -> dict[str, np.ndarray]:
        """arm -> X_G_P, the piece's model frame in the measured TCP frame. Raise PlanningError if unknown."""
        raise NotImplementedError

    def resting_pose(self, part: str) -> np.ndarray:
        """Where the model frame of a piece the table holds lies now (skills/pick/rest.py): by default where
        the plan found it (pick planned from a look at it lying there). Raise PlanningError if unknown."""
        plan = self.ctx.task.plan
        if plan is None:
            raise PlanningError(f"no plan placed {part!r}")
        return plan.alignment

    def run(self) -> Run:
        ctx, p = self.ctx, self.params
        plan, grasped = ctx.task.plan, ctx.task.grasped
        moving = ctx.task.moving(ctx.arms)
        if plan is None or not moving or set(grasped) != set(moving):
            return Result.fail("align needs both pieces held, or one held and the other on the table (run pick first)")
        parts = {arm: ctx.task.parts[arm] for arm in moving}
        try:
            in_hand = self.measure_in_hand(parts)
            planned, direction = self._planned(plan)
        except PlanningError as exc:
            return Result.fail(f"measuring the pieces: {exc}")
        self._rises: tuple[float, ...] = ()
        found = self._alignment_with_room(planned, direction, in_hand)
        if found is None and any(way is None for way in self._ways.values()):
            self._rises = RISES_M  # the poses whose every way dipped, again with the hands going up first
            found = self._alignment_with_room(planned, direction, in_hand)
        if found is None and (low := sum(way is None for way in self._ways.values())):
            return Result.fail(f"no way to an alignment pose keeps the arms, the hands and the pieces off the table "
                               f"(every way to the {low} pose{'s' * (low != 1)} both arms reach goes too low)")
        if found is None and ctx.task.resting:
            return Result.fail("no IK solution for the alignment pose above the piece on the table")
        if found is None:
            return Result.fail(f"no IK solution for the alignment poses (turned by {list(ROLLS_DEG)} deg, "
                               f"moved by {SHIFTS_M} m)")
        M, roll = found.M, found.roll
        log_alignment(ctx, M, direction, found.targets)
        for via in found.path[:-1]:
            yield from move_until_blocked(ctx, via, p.speed, accel=p.carry_accel)
        if not (yield from move_until_blocked(ctx, found.goals, p.speed, accel=p.carry_accel)):
            ctx.log("align: an arm stopped short of its alignment pose (held back by contact)", "WARN")
        yield from ctx.wait(p.settle_s)
        if dropped := self._dropped():
            return Result.fail(f"{', '.join(dropped)} lost its piece on the way to the alignment pose")
        M, roll, in_hand, misses = yield from self._correct(parts, planned, direction, M, roll, in_hand)
        if dropped := self._dropped():
            return Result.fail(f"{', '.join(dropped)} lost its piece while correcting the alignment pose")
        if any(dp > p.max_miss_m for dp, _ in misses.values()):
            return Result.fail("the pieces stayed off their alignment targets by " + ", ".join(
                f"{arm} {dp * 1000:.0f} mm {dq:.0f} deg" for arm, (dp, dq) in misses.items()) +
                f" (more than max_miss_m = {p.max_miss_m * 1000:g} mm){self._held_back}")
        ctx.task.alignment = Alignment(M, direction, in_hand, self._gap, roll)
        wider = f", the pieces {self._gap * 100:g} cm apart" if self._gap != p.gap_m else ""
        if ctx.task.resting:
            return Result.ok(f"aligned above the piece on the table{wider}")
        return Result.ok(f"aligned (turned {roll} deg about the direction{wider})")

    def _planned(self, plan) -> tuple[np.ndarray, np.ndarray]:
        """(the alignment pose M to start from, the unit disassembly direction there): the plan's; where the
        table holds a piece, M is where that piece lies now and the direction turns with it."""
        direction = plan.disassembly_dir / np.linalg.norm(plan.disassembly_dir)
        if not self.ctx.task.resting:
            return plan.alignment, direction
        (part,) = self.ctx.task.resting.values()
        M = self.resting_pose(part)
        return M, direction_at(plan.alignment, direction, M)

    def _standoff(self, M: np.ndarray, direction: np.ndarray, gap: float, in_hand: dict[str, np.ndarray],
                  seeds: dict[str, np.ndarray]) -> dict[str, np.ndarray] | None:
        """Joint goals (IK from `seeds`) with the pieces `standoff_m` further apart along the direction than
        at the alignment pose, or None if an arm cannot reach them. Carried there first, the pieces and
        hands come together along the line between them, not across each other's paths (two joint-space
        motions from the table to the alignment pose can sweep one hand through the other piece)."""
        return goals_at(self.ctx, M, direction, gap + self.params.standoff_m, in_hand, seeds)

    def _found(self, M: np.ndarray, roll: float, targets: dict[str, np.ndarray], goals: dict[str, np.ndarray],
               direction: np.ndarray, gap: float, in_hand: dict[str, np.ndarray], carried: dict[str, np.ndarray],
               halves: dict[str, float]) -> Found | None:
        """The pose with the way there from where the arms stand, via the standoff; None if a motion on every
        way would take an arm, its hand or its piece down to the table (skills/align/carry.py). `carried`:
        arm -> its piece's points in the hand (TCP frame); `halves`: where its fingers hold it."""
        ctx = self.ctx
        start = {arm: ctx.state(arm).q for arm in goals}
        # the standoff solved from the alignment pose, else from where the arms stand (another IK branch);
        # straight there where neither is reached
        seeds = (goals, start) if self.params.standoff_m > 0.0 else ()
        vias = [via for via in (self._standoff(M, direction, gap, in_hand, q) for q in seeds) if via is not None]
        for via in vias:
            if first_dip(ctx, [start, via, goals], carried, halves) is None:
                return Found(M, roll, targets, goals, [via, goals])
        if not vias and first_dip(ctx, [start, goals], carried, halves) is None:
            return Found(M, roll, targets, goals, [goals])
        # every way dips (a motion that changes IK branch folds the arm down on the way: oracle seed 24's
        # left arm to 0.5 cm into the table from the lift to a pose above a low piece on the table): where
        # no pose has a way otherwise (`run`), up from where the arms stand first, across above the standoff,
        # then down to it (or, where no standoff is reached, from up there straight to the pose)
        for rise in self._rises:
            if (up := self._risen(start, rise)) is None:
                continue
            ways = [[up, over, via, goals] for via in vias if (over := self._risen(via, rise)) is not None]
            for way in ways or ([[up, goals]] if not vias else []):
                if first_dip(ctx, [start, *way], carried, halves) is None:
                    return Found(M, roll, targets, goals, way)
        return None

    def _risen(self, q: dict[str, np.ndarray], rise: float) -> dict[str, np.ndarray] | None:
        """Joint goals (IK from `q`) with the hands `rise` above where they are at `q`, or None."""
        up = np.array([0.0, 0.0, rise])
        raised = {arm: translated(self.ctx.kinematics.tcp_pose(arm, qa), up) for arm, qa in q.items()}
        return goals_for(self.ctx, raised, q)

    def _alignment_with_room(self, planned: np.ndarray, direction: np.ndarray, in_hand: dict[str, np.ndarray],
                             ) -> Found | None:
        """`_reachable_alignment` at `gap_m`; where something meets there at every pose, at the first of
        `wider_gaps_m` with a pose where nothing meets at that gap (`self._gap`: the gap chosen)."""
        self._gap = self.params.gap_m
        found, room = self._reachable_alignment(planned, direction, in_hand, self._gap)
        if found is None or room:
            return found
        held_back = self._held_back
        for gap in (g for g in self.params.wider_gaps_m if g > self.params.gap_m):
            wider, room = self._reachable_alignment(planned, direction, in_hand, gap, log=False)
            if wider is not None and room:
                self.ctx.log(f"align: nothing meets with the pieces {gap * 100:g} cm apart; aligning there", "WARN")
                self._gap = gap
                return wider
        self._held_back = held_back
        return found

    def _reachable_alignment(self, planned: np.ndarray, direction: np.ndarray, in_hand: dict[str, np.ndarray],
                             gap: float, log: bool = True) -> tuple[Found | None, bool]:
        """(the pose found or None, whether nothing meets there at the pieces `gap` apart), the pieces `gap`
        from assembled: the planned alignment pose, else the first turned / moved one both arms reach,
        there and at the assembled pose, without the arms, the hands (their fingers where they hold the
        pieces) or an arm and the other piece coming within `WIDE_M` of each other at either
        (skills/align/reach.py); failing that, the first with the best fit found (clear by `clearance_m`;
        clear at the gap, something meeting once assembled: the push stops short; something meeting at the
        gap), then the first reached at the gap only with nothing meeting there (the arms, the hands, the
        pieces, the table), else the first reached at the gap only. Poses whose way there goes down to the
        table are left out (`_found`)."""
        ctx = self.ctx
        self._held_back = ""  # what met at every pose of the latest search, for `run`'s failure reason
        best: dict[int, Found] = {}  # fit (skills/align/reach.py) -> the first pose with it
        reachable = clear_at_gap = None  # the first pose reached at the gap only; ... with nothing meeting there
        clashes: dict[str, int] = {}
        halves = fingers_on_pieces(ctx, in_hand)  # both held: measured
        carried = {arm: piece_points(ctx, arm, X_GP) for arm, X_GP in in_hand.items()}
        self._ways: dict[int, Found | None] = {}  # pose -> the way there (`_found`), worked out when first asked

        for k, (M, roll) in enumerate(alignment_poses(planned, direction, fixed=bool(ctx.task.resting))):
            targets = gripper_targets(piece_targets(M, direction, gap, ctx.arms, ctx.task.resting), in_hand)
            if (goals := goals_for(ctx, targets)) is None:
                continue

            def way(M=M, roll=roll, targets=targets, goals=goals, k=k) -> Found | None:
                if k not in self._ways:
                    self._ways[k] = self._found(M, roll, targets, goals, direction, gap, in_hand, carried, halves)
                return self._ways[k]

            reachable = reachable or way()
            if (assembled := goals_at(ctx, M, direction, 0.0, in_hand, goals)) is None:
                if clear_at_gap is None and clash_at(ctx, M, direction, goals, gap,
                                                     self.params.clearance_m, halves) is None:
                    clear_at_gap = way()
                continue
            fit, why = fit_at(ctx, M, direction, gap, goals, assembled, self.params.clearance_m, halves)
            if why is not None:
                clashes[why] = clashes.get(why, 0) + 1
            if fit in best or (found := way()) is None:
                continue
            if fit == CLEAR_WIDE:
                return found, True
            best[fit] = found
        if clashes and max(best, default=UNREACHABLE) < CLEAR:
            if log:
                ctx.log("align: at every alignment pose both arms reach, something meets (" +
                        ", ".join(f"{why}: {n}" for why, n in clashes.items()) + ")", "WARN")
            self._held_back = f"; at every alignment pose something meets ({max(clashes, key=clashes.get)})"
        if not best and reachable is not None and log:
            ctx.log("align: no alignment pose lets both arms reach the assembled pose; taking one reached at the gap"
                    + (" with nothing meeting there" if clear_at_gap else ", where something meets"), "WARN")
        if best:
            return best[max(best)], max(best) >= CLEAR_AT_GAP
        return clear_at_gap or reachable, clear_at_gap is not None

    def _correct(self, parts: dict[str, str], planned: np.ndarray, direction: np.ndarray, M: np.ndarray,
                 roll: float, in_hand: dict[str, np.ndarray]) -> Generator[None, None, tuple]:
        """Measure the in-hand poses again and move the grippers until the pieces sit at their targets
        (at M, else at the first reachable turned / moved alignment pose); returns (M, roll, in-hand poses,
        arm -> (m, deg) the pieces missed their targets by at the last measurement: empty if none)."""
        ctx, p = self.ctx, self.params
        misses: dict[str, tuple[float, float]] = {}
        for _ in range(p.corrections):
            try:
                again = self.measure_in_hand(parts)
            except PlanningError as exc:
                ctx.log(f"align: no correction ({exc})", "WARN")
                break
            pieces = piece_targets(M, direction, self._gap, ctx.arms, ctx.task.resting)
            misses = {arm: pose_error(ctx.tcp_pose(arm) @ again[arm], pieces[arm]) for arm in again}
            ctx.log("align: pieces off their targets by " + ", ".join(
                f"{arm} {dp * 1000:.1f} mm {dq:.1f} deg" for arm, (dp, dq) in misses.items()))
            for arm, (dp, dq) in misses.items():  # the correction's evidence, for `runtime review`
                ctx.recorder.scalars(f"/task/align/{arm}/target_miss_mm", 1000 * dp)
                ctx.recorder.scalars(f"/task/align/{arm}/target_miss_deg", dq)
            in_hand = again
            if all(dp <= p.correct_m and dq <= p.correct_deg for dp, dq in misses.values()):
                break
            goals = goals_for(ctx, gripper_targets(pieces, again))
            if goals is None or goals_at(ctx, M, direction, 0.0, again, goals) is None:
                found, _ = self._reachable_alignment(planned, direction, again, self._gap)
                if found is None:
                    ctx.log("align: no corrected alignment pose has an IK solution; keeping this one", "WARN")
                    break
                M, roll, goals = found.M, found.roll, found.goals
            yield from move_until_blocked(ctx, goals, p.correction_speed, accel=p.carry_accel)
            yield from ctx.wait(p.settle_s)
            if self._dropped():
                break
        return M, roll, in_hand, misses

    def _dropped(self) -> list[str]:
        return [arm for arm in self.ctx.task.moving(self.ctx.arms) if self.ctx.state(arm).gripper_width < 0.002]
