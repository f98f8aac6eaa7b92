"""`pick`: both arms grasp their piece and lift it.

Per arm: a grasp candidate from the planner (the plan is made once, from the first observation, and kept
in `ctx.task`), pre-grasp `pregrasp_m` back along the approach axis, a straight approach, a close
with a force limit, the checks (the fingers stopped on something: the gap; the piece moved with the hand:
the gap again after the lift; the pieces undisturbed by the approach: a second observation at the grasp
poses), then a lift.

An arm whose grasp held keeps its piece across retries; a retry (`ctx.attempt` = k) takes, for each arm
still empty, the next untried candidate (the heuristic's are new points, each at its best x-axis turn of
60 deg steps; PAPER.md), candidates without an IK solution are skipped. A failed hand goes back to its
start pose (`q0`), so the next look at the table sees the pieces; if they moved since the plan (the failed
grasp nudged one) and no piece is held yet, the retry plans again; so it does where no candidate is left
that an arm reaches (the planners sample new ones). Free-space motions run at `speed`, only the approach is
slow.

Before the first grasp, a piece may be set down elsewhere: turned seam-down (skills/pick/turn.py), or,
lying seam-up where every hand on it would meet the other piece, set down at the table's centre for the
table to hold (skills/pick/rest.py); the other arm alone then picks its piece.

Implementations differ only in the planner: `heuristic` (the paper's data-collection heuristic, on the
camera's clouds), `service` (the same request sent to the inference service), `oracle` (the simulator's
ground truth; an upper bound and a debugging aid)."""
from __future__ import annotations

from dataclasses import replace
from typing import ClassVar, Generator

import numpy as np

from hw.panda import limits as panda
from models.plan import AssemblyPlan
from models.planner import PlanningError, Policy
from perception.observation import Observation
from skills.align.reach import MEETS, UNREACHABLE, clear_of_table, fingers_on_pieces, goals_at
from skills.align.targets import piece_targets
from skills.base import Result, Run, Skill
from skills.geometry import inverse, pose_error, translated, unit
from skills.motion import close_grippers, move_grippers, move_until_blocked, solve_ik_within_limits
from skills.observation import displacement, observe_parts
from skills.pick.approach import approach
from skills.pick.draw import log_grasps
from skills.pick.grasp_choice import GraspChoice, choose_grasps
from skills.pick.params import FittedPickParams, PickParams
from skills.pick.rest import Spot, reached_spots, rest_poses, rest_spots
from skills.pick.set_down import HeldPose, set_down
from skills.pick.turn import placements, seam_direction, seam_off_down_deg, turn_seam_down
from skills.piece_poses import register_held, register_on_table
from skills.policies.hand_fit import HandFitted
from skills.policies.heuristic import HeuristicPolicy


class PickSkill(Skill):
    """Shared execution; subclasses say where the plan comes from (`planner`)."""

    skill = "pick"
    impl: ClassVar[str] = ""
    Params = PickParams

    def planner(self) -> Policy:
        raise NotImplementedError

    # -- planning ---------------------------------------------------------------------------------
    def piece_poses(self, obs: Observation | None = None) -> dict[str, np.ndarray]:
        """part -> where its model frame (the unbroken object's frame) lies in the world now, as this
        implementation knows it (`obs`: the view to register, when planning); empty when it cannot
        know (then every grasp counts as clearing the others)."""
        return {}

    def _plan(self, obs: Observation) -> AssemblyPlan:
        task = self.ctx.task
        if task.plan is None:
            obs = replace(obs, poses=self.piece_poses(obs))
            if task.resting and not task.grasped and (why := self._rest_lost(obs.poses)):
                self._give_up_rest(why)
            try:
                plan = self.planner().plan(obs, self.ctx.arms, self.ctx.rng)
            except PlanningError as exc:
                if not task.resting:
                    raise
                self.ctx.log(f"pick: no plan for both pieces ({exc}); the moving arm's grasps alone", "WARN")
                plan = self._plan_moving_arm(obs)
            if task.resting:
                plan = self._onto_resting(plan, obs.poses)
            task.plan = plan
            task.plan_observation = obs
            task.parts = {**task.parts, **{arm: g.part for arm, g in plan.grasps.items()}}
            for arm, options in plan.candidates.items():
                log_grasps(self.ctx, f"/world/plan/grasp_candidates/{arm}", options, (240, 200, 60))
            self.ctx.log(f"pick: plan from '{plan.source}': direction {np.round(plan.disassembly_dir, 3).tolist()}")
        return task.plan

    def _plan_moving_arm(self, obs: Observation) -> AssemblyPlan:
        """Where the table holds a piece and the planner found no plan for both (no grasp on the piece lying
        there, which no hand takes now): the moving arm's candidates alone (`Policy.regrasp`), for bringing
        its piece onto the other along the direction the set-down was chosen by."""
        task = self.ctx.task
        (part,) = task.resting.values()
        (arm,) = task.moving(self.ctx.arms)
        if part not in obs.poses:
            raise PlanningError(f"{part!r} rests on the table, but where it lies is not known")
        M = obs.poses[part]
        onto = AssemblyPlan(grasps={}, disassembly_dir=M[:3, :3] @ task.resting_direction, alignment=M)
        candidates = self.planner().regrasp(obs, onto, arm, task.parts[arm], self.ctx.rng)
        if not candidates:
            raise PlanningError(f"no grasp candidate for {arm} on {task.parts[arm]!r}")
        return replace(onto, grasps={arm: candidates[0]}, candidates={arm: candidates}, source=self.planner().name)

    def _give_up_rest(self, why: str) -> None:
        """The piece the table holds becomes a piece to pick like the other (`why`: for the log)."""
        self.ctx.log(f"pick: {why}; both arms pick again", "WARN")
        self.ctx.task.resting, self.ctx.task.resting_direction = {}, None

    def _rest_lost(self, poses: dict[str, np.ndarray]) -> str | None:
        """Why the piece set down for the table to hold no longer serves (it toppled as it was let go, or
        lies otherwise than it was put): the other piece's way onto it points down (it was set down seam-up,
        so that the other comes from above); None while it serves or where it lies is not known."""
        task = self.ctx.task
        ((arm, part),) = task.resting.items()
        if part not in poses:
            return None
        M = poses[part]
        (other,) = task.moving(self.ctx.arms)
        way = unit(piece_targets(M, M[:3, :3] @ task.resting_direction, 1.0, self.ctx.arms, task.resting)[other][:3, 3]
                   - M[:3, 3])  # from the piece on the table to where the other piece is aligned above it
        if way[2] >= 0.0:
            return None
        return (f"{part!r} on the table lies with its seam {np.degrees(np.arccos(np.clip(way[2], -1, 1))):.0f} deg "
                "from facing up: the other piece's way onto it goes down")

    def _onto_resting(self, plan: AssemblyPlan, poses: dict[str, np.ndarray]) -> AssemblyPlan:
        """A plan for two held pieces made into one for bringing a piece onto the piece the table holds
        (skills/pick/rest.py): the alignment pose M is where that piece lies (its model frame), the
        disassembly direction the one its place was chosen by, turned with it."""
        task = self.ctx.task
        (part,) = task.resting.values()
        if part not in poses:
            raise PlanningError(f"{part!r} rests on the table, but where it lies is not known")
        M = poses[part]
        return replace(plan, alignment=M, disassembly_dir=M[:3, :3] @ task.resting_direction)

    # -- execution -----------------------------------------------------------------------------------
    def run(self) -> Run:
        ctx, p = self.ctx, self.params
        grasped = ctx.task.grasped
        for arm in list(grasped):  # a held piece can slip out while the other arm retries
            if (why := self._gap_problem(arm, "holding it through a retry")) is not None:
                ctx.log(f"pick: {why}; picking it again", "WARN")
                del grasped[arm]
                ctx.set_gripper(arm, panda.GRIPPER_WIDTH_MAX)
        active = [arm for arm in ctx.task.moving(ctx.arms) if arm not in grasped]
        if not active:
            return Result.ok(self._holding())
        try:
            parts = ctx.task.parts
            on_table = [parts[arm] for arm in active] if grasped and all(arm in parts for arm in active) else None
            before = yield from self._settled_observation(on_table)  # a held piece may be out of view
            self._forget_stale_plan(before, active)
            plan = self._plan(before)
            active = [arm for arm in ctx.task.moving(ctx.arms) if arm not in grasped]  # a rest lost: both again
            plan = self._follow_moved_pieces(plan, before, active)
        except PlanningError as exc:
            return Result.fail(f"planning: {exc}")
        choice = choose_grasps(ctx, p, active, plan, {arm: ctx.tcp_pose(arm) for arm in grasped}, self.piece_poses())
        if isinstance(choice, str):
            if not grasped:  # the planners sample their candidates: the next attempt draws new ones
                ctx.log(f"pick: {choice}; planning again", "WARN")
                ctx.task.forget_plan()
            return Result.fail(choice)
        if ctx.task.resting and not grasped and p.alignment_checks and choice.fit == UNREACHABLE:
            why = (f"no grasp of {', '.join(active)} reaches onto the piece on the table "
                   f"({', '.join(ctx.task.resting.values())})")
            self._give_up_rest(why)
            ctx.task.rest_tries = max(ctx.task.rest_tries, p.max_rests)  # set down again, it would lie alike
            ctx.task.forget_plan()
            return Result.fail(why)
        if (turn := self._piece_to_turn(choice, plan, active)) is not None:
            return (yield from self._turn(choice, turn))
        if (rest := self._piece_to_rest(choice, plan, active)) is not None:
            return (yield from self._rest(choice, plan, *rest))
        chosen = choice.grasps
        log_grasps(ctx, "/world/pick/chosen", [c[0] for c in chosen.values()], (60, 220, 90), length=0.08)
        ctx.log(f"pick attempt {ctx.attempt}: " + ", ".join(
            f"{arm} at {np.round(c[0].contact_point, 3).tolist()}" for arm, c in chosen.items()))
        seen = ctx.task.plan_observation
        if why := (yield from approach(ctx, p, chosen, seen, {arm: self._start_pose(arm) for arm in active})):
            return Result.fail(why)
        failures: dict[str, str | None] = {arm: None for arm in active}
        try:
            reached = observe_parts(ctx, [plan.grasps[arm].part for arm in active])
        except PlanningError as exc:  # the hands hide a piece: the disturbance cannot be judged by camera
            ctx.log(f"pick: disturbance not checked at the grasp poses ({exc})", "WARN")
            reached = None
        for arm in active if reached is not None else ():
            part = plan.grasps[arm].part
            moved = displacement(before, reached, part)
            failures[arm] = (f"{arm}: the approach pushed {part!r} by {moved * 100:.1f} cm"
                             if moved > p.max_disturbance_m else None)
        ctx.log("pick: TCP off the grasp pose by " + ", ".join(
            f"{arm} {np.linalg.norm(ctx.tcp_pose(arm)[:3, 3] - chosen[arm][0].X_WG[:3, 3]) * 1000:.1f} mm"
            for arm in active) + " before closing")
        yield from close_grippers(ctx, {arm: p.grasp_force_n for arm in active})
        for arm in active:
            failures[arm] = failures[arm] or self._gap_problem(arm, "closing")
            ctx.task.tcp_at_grasp[arm] = ctx.tcp_pose(arm)
        goals = {}
        for arm in active:
            lifted = translated(chosen[arm][0].X_WG, np.array([0.0, 0.0, p.lift_m]))
            q = solve_ik_within_limits(ctx, arm, lifted, chosen[arm][2])
            goals[arm] = q if q is not None else chosen[arm][1]
        for arm in active:
            if failures[arm] is not None:
                ctx.set_gripper(arm, panda.GRIPPER_WIDTH_MAX)
                goals[arm] = chosen[arm][1]  # back to the pre-grasp, open
        yield from ctx.wait(0.2)
        yield from move_until_blocked(ctx, goals, p.lift_speed, accel=p.lift_accel)
        for arm in active:
            if failures[arm] is None:
                failures[arm] = self._gap_problem(arm, "lifting")
        holding = [arm for arm in active if failures[arm] is None]
        for arm, why in (yield from self._hold_test(holding)).items():
            failures[arm] = why
        for arm, why in self._out_of_reach_onto_resting([arm for arm in holding if failures[arm] is None],
                                                        plan).items():
            failures[arm] = why
            yield from self._put_back(arm, chosen[arm])
        for arm in active:
            if failures[arm] is None:
                grasped[arm] = chosen[arm][0]
        bad = {arm: why for arm, why in failures.items() if why is not None}
        for arm, why in bad.items():
            ctx.set_gripper(arm, panda.GRIPPER_WIDTH_MAX)
            ctx.log(f"pick failed: {why}", "WARN")
        if bad:  # the empty hands go back to the start pose, out of the camera's view of the pieces
            yield from move_until_blocked(ctx, {arm: self._start_pose(arm) for arm in bad}, p.speed)
            return Result.fail("; ".join(bad.values()))
        return Result.ok(self._holding())

    def _out_of_reach_onto_resting(self, arms: list[str], plan: AssemblyPlan) -> dict[str, str]:
        """Where the table holds a piece: arm -> why, for each of `arms` whose piece hangs in the hand so that
        the arm does not reach the pose above the piece on the table (a piece turned in the grip on the lift,
        42 deg on the heuristic's seed 21; `align` has no other pose to try there, so the grasp is not
        carried: the retry takes another)."""
        ctx, p = self.ctx, self.params
        if not ctx.task.resting or ctx.task.plan_observation is None:
            return {}
        seen = ctx.task.plan_observation.poses
        direction = unit(plan.disassembly_dir)
        out = {}
        for arm in arms:
            part = ctx.task.parts[arm]
            if part not in seen:
                continue
            carried = ctx.tcp_pose(arm) @ inverse(ctx.task.tcp_at_grasp[arm]) @ seen[part]
            X_WP = self.held_pose(arm, part, carried)
            in_hand = {arm: inverse(ctx.tcp_pose(arm)) @ X_WP}
            goals = goals_at(ctx, plan.alignment, direction, p.alignment_gap_m, in_hand)
            if goals is None or not clear_of_table(ctx, goals, in_hand, fingers_on_pieces(ctx, in_hand)):
                out[arm] = (f"{arm}: {part!r} hangs {pose_error(X_WP, carried)[1]:.0f} deg off the grasp, where the "
                            "arm cannot bring it onto the piece on the table; put back")
        return out

    def _put_back(self, arm: str, chosen: tuple) -> Generator[None, None, None]:
        """Lower the held piece back to where it was grasped (chosen: grasp, q_pre, q_grasp, q_hover), let go
        and back off to the pre-grasp."""
        ctx, p = self.ctx, self.params
        _, q_pre, q_grasp, _ = chosen
        yield from move_until_blocked(ctx, {arm: q_grasp}, p.lift_speed, accel=p.lift_accel)
        yield from move_grippers(ctx, {arm: (panda.GRIPPER_WIDTH_MAX, None)})
        yield from move_until_blocked(ctx, {arm: q_pre}, p.approach_speed)

    def _holding(self) -> str:
        task = self.ctx.task
        return f"holding {', '.join(g.part for g in task.grasped.values())}" + "".join(
            f"; {part} on the table" for part in task.resting.values())

    def _piece_to_turn(self, choice: GraspChoice, plan: AssemblyPlan, active: list[str]
                       ) -> tuple[str, np.ndarray, np.ndarray] | None:
        """(arm, its piece's pose, where its seam faces) of the piece to turn seam-down before picking
        (skills/pick/turn.py), None to pick as chosen: only when no grasp set lets the hands meet (the best
        checked one has something meeting at the alignment gap already), no piece is held, turns are left,
        and a piece's seam faces more than `turn_min_deg` from down and its chosen grasp can set it down
        seam-down (`placements`). The arm whose hand meets the other
        piece whatever grasp it takes goes first, then the piece whose seam faces furthest from down."""
        ctx, p = self.ctx, self.params
        if ctx.task.turns >= p.max_turns or p.alignment_checks == 0 or choice.fit > MEETS \
                or len(active) < len(ctx.arms):
            return None
        poses, shapes = self.piece_poses(), ctx.task.imaginary_points
        options = []
        for arm in active:
            part = ctx.task.parts.get(arm)
            if part not in poses or part not in shapes:
                return None
            seam = seam_direction(plan, ctx.arms, arm, poses[part])
            off = seam_off_down_deg(seam)
            grasp = choice.grasps[arm][0]
            if off > p.turn_min_deg and placements(grasp.X_WG, poses[part], shapes[part], seam,
                                                   ctx.cfg.scene.table.top_z, p.turn_drop_m, p.turn_max_drop_m,
                                                   p.turn_max_off_deg):
                options.append(((not choice.clears_pieces[arm], off), arm, poses[part], seam))
        if not options:
            return None
        _, arm, pose, seam = max(options, key=lambda o: o[0])
        return arm, pose, seam

    def _turn(self, choice: GraspChoice, turn: tuple[str, np.ndarray, np.ndarray]) -> Run:
        """Turn one piece seam-down with the grasp chosen for it, then fail the attempt: the retry plans
        again where the pieces lie now."""
        ctx, p = self.ctx, self.params
        arm, pose, seam = turn
        chosen = {arm: choice.grasps[arm]}
        grasp = chosen[arm][0]
        seen = ctx.task.plan_observation  # the plan's view, forgotten below
        ctx.log(f"pick: no grasp set lets the hands meet; {arm} turns {grasp.part!r} seam-down first (its seam "
                f"faces {seam_off_down_deg(seam):.0f} deg from down)", "WARN")
        ctx.task.turns += 1  # counted now: a turn cut short by the state's timeout counts too
        ctx.task.forget_plan()  # the piece will lie elsewhere
        outcome = yield from turn_seam_down(ctx, p, chosen, seen, pose, ctx.task.imaginary_points[grasp.part],
                                            seam, self._start_pose(arm), self._gap_problem)
        ctx.log(f"pick: {arm}: {outcome}")
        return Result.fail(f"no grasp set let the hands meet; {arm}: {outcome}")

    def _piece_to_rest(self, choice: GraspChoice, plan: AssemblyPlan, active: list[str]
                       ) -> tuple[str, dict[str, np.ndarray], list[Spot]] | None:
        """(arm, where the pieces lie, the spots to set its piece down at) of the piece to set down for the
        table to hold (skills/pick/rest.py), None to pick as chosen: only while no piece is held or rests,
        tries are left (`max_rests`), one arm's hand meets the other piece whatever grasp it takes while the
        other arm has a grasp that clears, the first arm's piece lies with its seam `rest_min_deg` or more
        from facing down (within 180 - rest_min_deg of up: the other piece comes down onto it), and there
        is a spot where the other arm reaches it (`reached_spots`)."""
        ctx, p = self.ctx, self.params
        if ctx.task.resting or ctx.task.rest_tries >= p.max_rests or len(active) < len(ctx.arms):
            return None
        poses = self.piece_poses()
        for arm, other in (ctx.arms, ctx.arms[::-1]):
            part = ctx.task.parts.get(arm)
            if part not in poses or ctx.task.parts.get(other) not in poses or choice.clears_pieces[arm] \
                    or not choice.clears_pieces[other]:
                continue
            seam = seam_direction(plan, ctx.arms, arm, poses[part])
            if seam_off_down_deg(seam) < p.rest_min_deg:
                continue
            first = p.rest_xy if p.rest_xy is not None else ctx.cfg.scene.table.center_xy
            base = next(a.base.xyz[:2] for a in ctx.cfg.arms if a.name == other)
            spots = rest_spots(seam, np.asarray(first, dtype=float), np.asarray(base, dtype=float))
            if reached := reached_spots(ctx, p, plan, arm, choice.grasps[arm], poses, spots):
                return arm, poses, reached
            ctx.log(f"pick: {part!r} lies seam-up, but wherever {arm} could set it down, {other} reaches neither "
                    "the alignment pose above it nor the assembled pose; picking both", "WARN")
        return None

    def _rest(self, choice: GraspChoice, plan: AssemblyPlan, arm: str, poses: dict[str, np.ndarray],
              spots: list[Spot]) -> Run:
        """Set one piece down for the table to hold, with the grasp chosen for it, at the first of `spots`
        it reaches, then fail the attempt: the retry plans again, for the other arm alone."""
        ctx, p = self.ctx, self.params
        chosen = {arm: choice.grasps[arm]}
        part = chosen[arm][0].part
        pose = poses[part]
        seen = ctx.task.plan_observation  # the plan's view, forgotten below
        ctx.log(f"pick: {part!r} lies seam-up and {arm}'s hand would meet the other piece whatever grasp it takes; "
                f"{arm} sets it down for the table to hold", "WARN")
        ctx.task.rest_tries += 1  # counted now: a try cut short by the state's timeout counts too
        ctx.task.forget_plan()  # the piece will lie elsewhere

        def hand_poses(X_WG: np.ndarray, X_WP: np.ndarray) -> list[tuple[np.ndarray, str]]:
            return rest_poses(X_WG, X_WP, ctx.task.imaginary_points[part], spots, ctx.cfg.scene.table.top_z,
                              p.turn_drop_m, lay=pose)  # upright again, as it lay, if it turned in the hand
        outcome, placed = yield from set_down(ctx, p, chosen, seen, pose, hand_poses, self._start_pose(arm),
                                              self._gap_problem, self._held_pose(part))
        if placed:
            ctx.task.resting[arm] = part
            ctx.task.resting_direction = plan.alignment[:3, :3].T @ unit(plan.disassembly_dir)
        ctx.log(f"pick: {arm}: {outcome}")
        return Result.fail(f"{part!r} lay seam-up, in the way of any hand on it; {arm}: {outcome}")

    def held_pose(self, arm: str, part: str, carried: np.ndarray) -> np.ndarray:
        """Where the piece `arm` holds lies now, as this implementation measures it: by default `carried`
        (its pose on the table carried with the hand since the grasp: a rigid grasp)."""
        return carried

    def _held_pose(self, part: str) -> HeldPose:
        """`held_pose` for `part`, logging how far the piece turned in the hand (set_down's `held`)."""
        def held(arm: str, carried: np.ndarray) -> np.ndarray:
            X_WP = self.held_pose(arm, part, carried)
            dp, dq = pose_error(X_WP, carried)
            self.ctx.log(f"pick: {part!r} hangs {dp * 1000:.0f} mm / {dq:.0f} deg off where the hand carried it")
            return X_WP
        return held

    def _start_pose(self, arm: str) -> np.ndarray:
        return np.asarray(next(a.q0 for a in self.ctx.cfg.arms if a.name == arm), dtype=float)

    def _forget_stale_plan(self, now: Observation, active: list[str]) -> None:
        """Drop the plan (and the tried candidates) if a piece moved since it was made (a failed grasp
        nudged it), while no arm holds a piece yet (align registers a held piece from the plan's view)."""
        task = self.ctx.task
        if task.plan is None or len(active) < len(self.ctx.arms):
            return
        moved = max(displacement(task.plan_observation, now, task.parts[arm]) for arm in active)
        if moved > self.params.replan_moved_m:
            self.ctx.log(f"pick: a piece moved {moved * 1000:.0f} mm since the plan; planning again")
            task.forget_plan()

    def _follow_moved_pieces(self, plan: AssemblyPlan, now: Observation, active: list[str]) -> AssemblyPlan:
        """While an arm holds its piece, a piece still on the table that moved since the plan (a failed
        grasp nudged or toppled it) gets new grasp candidates where it lies now, all untried again; the
        plan's direction and alignment, and its view of the held piece, stay (align registers the held
        piece from it). The planner makes them (`Policy.regrasp`), or, where it cannot, the old ones
        move with the piece's measured motion."""
        task, ctx = self.ctx.task, self.ctx
        if len(active) == len(ctx.arms):
            return plan
        for arm in active:
            part = task.parts[arm]
            moved = displacement(task.plan_observation, now, part)
            if moved <= self.params.replan_moved_m:
                continue
            before = task.plan_observation.poses.get(part)
            task.table_registration.pop(part, None)
            poses = self.piece_poses(now)
            candidates = self.planner().regrasp(replace(now, poses=poses), plan, arm, part, ctx.rng)
            if candidates is None and before is not None and part in poses:
                motion = poses[part] @ inverse(before)
                candidates = [replace(g, X_WG=motion @ g.X_WG, contact_point=motion[:3, :3] @ g.contact_point
                                      + motion[:3, 3]) for g in plan.candidates.get(arm) or [plan.grasps[arm]]]
            if not candidates:
                continue
            ctx.log(f"pick: {part!r} moved {moved * 1000:.0f} mm since the plan; {len(candidates)} new grasp "
                    f"candidates for {arm}")
            plan = replace(plan, grasps={**plan.grasps, arm: candidates[0]},
                           candidates={**plan.candidates, arm: candidates})
            task.plan_observation = replace(task.plan_observation,
                                            parts={**task.plan_observation.parts, part: now.parts[part]},
                                            poses={**task.plan_observation.poses, **({part: poses[part]} if part in poses else {})})
            task.tried_grasps[arm] = []
            log_grasps(ctx, f"/world/plan/grasp_candidates/{arm}", candidates, (240, 200, 60))
        task.plan = plan
        return plan

    def _settled_observation(self, only: list[str] | None = None) -> Generator[None, None, Observation]:
        """An observation (of the pieces `only`, default all) once they have come to rest (they settle
        after being dropped on the table, or after a failed grasp nudged them): two views `settle_s`
        apart that agree within 2 mm."""
        ctx, p = self.ctx, self.params
        obs = observe_parts(ctx, only)
        for _ in range(p.settle_checks):
            yield from ctx.wait(p.settle_s)
            again = observe_parts(ctx, only)
            still = all(displacement(obs, again, n) < 0.002 for n in again.parts)
            obs = again
            if still:
                break
        return obs

    def _hold_test(self, arms: list[str]) -> Generator[None, None, dict[str, str]]:
        """After the lift, the piece hangs in the grip for `hold_test_s`: fingers that keep closing are a
        piece sliding out of a friction grasp (along a taper, or off an edge), so it is put back rather
        than carried. Fingers that closed more than `max_slide_m` are watched for up to `hold_retests`
        windows more: a piece that slid a little and then held still (the pads seated on a face that holds)
        passes. arm -> why, for the hands that kept sliding."""
        ctx, p = self.ctx, self.params
        if not arms or p.hold_test_s <= 0.0:
            return {}
        start = {arm: ctx.state(arm).gripper_width for arm in arms}
        sliding = list(arms)
        for window in range(1 + p.hold_retests):
            before = {arm: ctx.state(arm).gripper_width for arm in sliding}
            yield from ctx.wait(p.hold_test_s)
            held = [arm for arm in sliding if before[arm] - ctx.state(arm).gripper_width <= p.max_slide_m]
            for arm in held:
                if window:
                    ctx.log(f"pick: {arm}'s piece slid {(start[arm] - before[arm]) * 1000:.1f} mm in the grip, "
                            f"then held still for {p.hold_test_s:g} s")
            sliding = [arm for arm in sliding if arm not in held]
            if not sliding:
                break
        return {arm: f"{arm}: the piece slid in the grip after the lift (fingers closed "
                     f"{(start[arm] - ctx.state(arm).gripper_width) * 1000:.1f} mm in "
                     f"{(1 + p.hold_retests) * p.hold_test_s:g} s)" for arm in sliding}

    def _gap_problem(self, arm: str, when: str) -> str | None:
        """The grasp check: the fingers stopped on something. Each check's gap is recorded
        (`/task/pick/<arm>/finger_gap_mm`) for `runtime review`."""
        width = self.ctx.state(arm).gripper_width
        self.ctx.recorder.scalars(f"/task/pick/{arm}/finger_gap_mm", 1000 * width)
        if width < self.params.min_finger_gap_m:
            return f"{arm}: fingers closed to {width * 1000:.1f} mm after {when}: nothing grasped"
        return None


class HeuristicPick(PickSkill):
    impl = "heuristic"

    def planner(self) -> Policy:
        return self.ctx.policy("heuristic")

    def piece_poses(self, obs: Observation | None = None) -> dict[str, np.ndarray]:
        """The pieces registered on the table (skills/piece_poses.py); a held piece carried with its hand
        since the fingers closed (a rigid grasp)."""
        task = self.ctx.task
        on_table = dict(task.table_registration)
        if obs is not None:
            on_table.update(register_on_table(self.ctx, obs))
        parts, grasped, closed = task.parts, task.grasped, task.tcp_at_grasp
        for arm in grasped:
            if parts.get(arm) in on_table and arm in closed:
                on_table[parts[arm]] = self.ctx.tcp_pose(arm) @ inverse(closed[arm]) @ on_table[parts[arm]]
        return on_table

    def held_pose(self, arm: str, part: str, carried: np.ndarray) -> np.ndarray:
        """The camera's view of the held piece registered near where the hand carried it; `carried` where the
        hand hides it or the view does not fit (skills/piece_poses.register_held)."""
        try:
            seen = observe_parts(self.ctx, [part]).parts[part]
        except (PlanningError, KeyError) as exc:
            self.ctx.log(f"pick: {part!r} in {arm}'s hand not measured ({exc}); carried with the hand", "WARN")
            return carried
        X_WP, fit = register_held(self.ctx, arm, part, seen, carried, self.params.max_icp_rms_m)
        if X_WP is None:
            self.ctx.log(f"pick: {part!r} in {arm}'s hand: {fit}; carried with the hand", "WARN")
            return carried
        return X_WP


class FittedPick(HeuristicPick):
    """A pick whose plan comes from another planner (`proposer`), its grasps fitted to the hand
    (skills/policies/hand_fit.py) unless `params.fit_to_hand` is false."""

    Params = FittedPickParams

    def proposer(self) -> Policy:
        raise NotImplementedError

    def planner(self) -> Policy:
        proposer = self.proposer()
        if not self.params.fit_to_hand:
            return proposer
        heuristic = self.ctx.policy("heuristic")
        assert isinstance(heuristic, HeuristicPolicy)
        return HandFitted(proposer, heuristic, self.params.fit_radius_m)


class ServicePick(FittedPick):
    """The plug-in point of a learned planner: the plan request goes to the inference service (a served
    heuristic's grasps already fit: fitting keeps them)."""

    impl = "service"

    def proposer(self) -> Policy:
        return self.ctx.policy("service")


class LearnedPick(FittedPick):
    """The paper's learned policy in this process: the shape model and BiAffordance of
    `services.affordance.params.checkpoints` where `services.affordance.policy` is `learned`, else the
    checkpoint shipped in models/weights/."""

    impl = "learned"

    def proposer(self) -> Policy:
        return self.ctx.policy("learned")


class OraclePick(PickSkill):
    impl = "oracle"
    uses_truth = True

    def planner(self) -> Policy:
        from skills.policies.oracle import OraclePolicy

        if self.ctx.truth is None or self.ctx.task.asset is None:
            raise PlanningError("the oracle needs the simulator's ground truth and the scene's asset")
        bases = {arm.name: np.asarray(arm.base.xyz, dtype=float) for arm in self.ctx.cfg.arms}
        return OraclePolicy(self.ctx.truth, self.ctx.task.asset, self.ctx.cfg.scene.table.top_z, bases)

    def piece_poses(self, obs: Observation | None = None) -> dict[str, np.ndarray]:
        return self.ctx.truth.object_poses() if self.ctx.truth is not None else {}

    def held_pose(self, arm: str, part: str, carried: np.ndarray) -> np.ndarray:
        return self.ctx.truth.object_poses()[part] if self.ctx.truth is not None else carried
