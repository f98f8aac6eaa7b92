"""`pick`: both arms grasp their piece and lift it.

Per arm: a grasp candidate from the planner (the plan is made once, from the first observation, and kept
on the blackboard), pre-grasp `pregrasp_m` back along the approach axis, a straight approach, a close
with a force limit, the checks (the fingers stopped on something: the gap; the piece moved with the hand:
the gap again after the lift; the pieces undisturbed by the approach: a second observation at the grasp
poses), then a lift.

An arm whose grasp held keeps its piece across retries; a retry (`ctx.attempt` = k) takes, for each arm
still empty, the next untried candidate (the heuristic's are new points, each at its best x-axis turn of
60 deg steps; PAPER.md), candidates without an IK solution are skipped. A failed hand goes back to its
start pose (`q0`), so the next look at the table sees the pieces; if they moved since the plan (the failed
grasp nudged one) and no piece is held yet, the retry plans again. Free-space motions run at `speed`, only
the approach is slow.

Implementations differ only in the planner: `heuristic` (the paper's data-collection heuristic, on the
camera's clouds), `service` (the same request sent to the inference service), `oracle` (the simulator's
ground truth; an upper bound and a debugging aid)."""
from __future__ import annotations

from dataclasses import replace
from typing import Annotated, ClassVar, Generator

import numpy as np
import rerun as rr
from pydantic import Field
from scipy.spatial import cKDTree

from hw.panda import limits as panda
from hw.types import Frame
from skills.geometry import sample_surface
from skills.hand import HAND_CLEARANCE_M, assembly_sweep, clear_once_assembled, pregrasp_width
from perception.observation import Observation
from skills.base import Result, Run, Skill, SkillParams
from skills.piece_poses import TABLE_REGISTRATION_KEY, register_on_table
from skills.plan import AssemblyPlan, GraspPose
from skills.policy import PlanningError, Policy

PLAN_KEY = "plan"  # blackboard: the AssemblyPlan
GRASPED_KEY = "grasped"  # blackboard: arm -> the GraspPose that holds its piece
TRIED_KEY = "tried_grasps"  # blackboard: arm -> indices of candidates already tried
PARTS_KEY = "parts"  # blackboard: arm -> the piece name it handles
OBSERVATION_KEY = "observation"  # blackboard: the Observation the plan was made from
TCP_AT_GRASP_KEY = "tcp_at_grasp"  # blackboard: arm -> measured TCP pose when its fingers closed
IMAGINARY_POINTS = 2048
IMAGINARY_NORMALS_KEY = "imaginary_normals"  # blackboard: part -> (N, 3) outward normals of the imaginary shape


def inverse(X: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = X[:3, :3].T
    out[:3, 3] = -X[:3, :3].T @ X[:3, 3]
    return out


def translated(X: np.ndarray, offset: np.ndarray) -> np.ndarray:
    out = X.copy()
    out[:3, 3] = X[:3, 3] + offset
    return out


def imaginary_shape(asset, n: int = IMAGINARY_POINTS, seed: int = 0) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """The imaginary assembled shape S: each piece's surface points in the unbroken object's frame (the
    runtime knows the object it is asked to assemble; the camera does not), and their outward normals."""
    rng = np.random.default_rng(seed)
    points, normals = {}, {}
    for piece in asset.pieces:
        points[piece.name], normals[piece.name] = sample_surface(piece.mesh(), n, rng)
    return points, normals


def camera_frame(ctx) -> Frame:
    """A frame from the first camera, logged to the recording."""
    frame = ctx.controller.backend.frame(ctx.cfg.scene.cameras[0].name)
    ctx.recorder.image(frame)
    return frame


def observe_parts(ctx, only: list[str] | None = None, frame: Frame | None = None) -> Observation:
    """One camera observation of the scene's pieces only (the label image also names robot links and the
    table; perception is asked about the pieces; `only`: just these, e.g. those still on the table while
    a hand holds the other out of view), with the imaginary shape attached. `frame`: one already taken
    (default: a new one, `camera_frame`)."""
    asset = ctx.blackboard.get("asset")
    if asset is None:
        return ctx.observe()
    names = [p.name for p in asset.pieces if only is None or p.name in only]
    frame = camera_frame(ctx) if frame is None else frame
    frame = replace(frame, label_names={k: v for k, v in frame.label_names.items() if v in names})
    try:
        obs = ctx.services.observe(frame)
    except ValueError as exc:  # perception.clouds.PerceptionError: a piece not seen well enough
        raise PlanningError(str(exc)) from None
    missing = [n for n in names if n not in obs.parts]
    if missing:
        raise PlanningError(f"the camera does not see piece(s) {missing} (sees {sorted(obs.parts)})")
    if "imaginary" not in ctx.blackboard:
        ctx.blackboard["imaginary"], ctx.blackboard[IMAGINARY_NORMALS_KEY] = imaginary_shape(asset, seed=ctx.cfg.seed)
    return replace(obs, parts={n: obs.parts[n] for n in names}, imaginary=ctx.blackboard["imaginary"])


def solve_ik_within_limits(ctx, arm: str, X: np.ndarray, seed: np.ndarray | None = None) -> np.ndarray | None:
    """IK that also respects the trajectory generator's joint margin (a goal it would clamp is no goal)."""
    q = ctx.solve_ik(arm, X, seed)
    limits = ctx.cfg.limits
    if q is None or np.any(q < limits.q_min()) or np.any(q > limits.q_max()):
        return None
    return q


def move_or_block(ctx, goals: dict[str, np.ndarray], speed: float, still_s: float = 0.3,
                  settle_max_s: float = 1.5, accel: float | None = None) -> Generator[None, None, bool]:
    """Move to joint goals (`speed`, `accel` as for ctx.move_joints); True on arrival, False once the
    trajectories are done but an arm is held back (blocked by contact) and has stopped moving for
    `still_s`, or has not arrived `settle_max_s` after."""
    if not all([ctx.controller.move_to(arm, q, speed, accel) for arm, q in goals.items()]):
        return False
    still_since = done_since = None
    while not all(ctx.controller.arrived(arm, 2e-3) for arm in goals):
        done_since = (done_since if done_since is not None else ctx.time()) \
            if all(ctx.controller.traj[arm].finished for arm in goals) else None
        if done_since is not None and ctx.time() - done_since > settle_max_s:
            return False
        done = all(ctx.controller.traj[arm].finished for arm in goals)
        resting = all(float(np.max(np.abs(ctx.state(arm).dq))) < 0.01 for arm in goals)
        still_since = (still_since if still_since is not None else ctx.time()) if done and resting else None
        if still_since is not None and ctx.time() - still_since >= still_s:
            return False
        yield
    return True


def close_gripper(ctx, arms: list[str], force: float, max_s: float = 1.0) -> Generator[None, None, None]:
    """Close on the piece with a force limit; done when the fingers stop, or after `max_s` (a squeezed
    piece can keep the fingers trembling above any speed threshold)."""
    t0 = ctx.time()
    for arm in arms:
        ctx.controller.set_gripper(arm, 0.0, force)
    yield from ctx.wait(max_s, until=lambda: ctx.time() > t0 + 0.15 and
                        all(abs(ctx.state(a).gripper_speed) < 5e-3 for a in arms))


def log_grasps(ctx, path: str, grasps: list[GraspPose], colour: tuple[int, int, int], length: float = 0.05) -> None:
    """Draw grasps as approach arrows (ending at the TCP) and x-axis ticks."""
    if not grasps:
        return
    tcp = np.array([g.X_WG[:3, 3] for g in grasps])
    approach = np.array([g.approach for g in grasps])
    ctx.recorder.log(f"{path}/approach", rr.Arrows3D(origins=tcp - length * approach, vectors=length * approach,
                                                    colors=[colour], radii=0.002))
    ctx.recorder.log(f"{path}/x_axis", rr.Arrows3D(origins=tcp, vectors=0.02 * np.array([g.x_axis for g in grasps]),
                                                  colors=[(220, 60, 60)], radii=0.001))


class PickParams(SkillParams):
    pregrasp_m: Annotated[float, Field(ge=0.02, le=0.3)] = 0.10
    lift_m: Annotated[float, Field(ge=0.0, le=0.4)] = 0.12
    grasp_force_n: Annotated[float, Field(gt=0.0, le=panda.GRIPPER_FORCE_MAX)] = 60.0
    min_finger_gap_m: Annotated[float, Field(ge=0.0, le=panda.GRIPPER_WIDTH_MAX)] = 0.003
    max_disturbance_m: Annotated[float, Field(gt=0.0, le=0.2)] = 0.01
    settle_s: Annotated[float, Field(gt=0.0, le=2.0)] = 0.3
    settle_checks: Annotated[int, Field(ge=0, le=10)] = 4
    hover_z_m: Annotated[float, Field(ge=0.0, le=0.6)] = 0.22  # via point above the table, from above
    speed: Annotated[float, Field(gt=0.0, le=1.0)] = 0.9  # free space; slow only on the approach
    approach_speed: Annotated[float, Field(gt=0.0, le=1.0)] = 0.25
    lift_speed: Annotated[float, Field(gt=0.0, le=1.0)] = 0.5  # the lift, the piece in a friction grasp:
    lift_accel: Annotated[float, Field(gt=0.0, le=1.0)] = 0.15  # ... gently (fractions of the limits)
    replan_moved_m: Annotated[float, Field(gt=0.0, le=0.05)] = 0.003  # a retry replans if a piece moved more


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
        bb = self.ctx.blackboard
        if PLAN_KEY not in bb:
            obs = replace(obs, poses=self.piece_poses(obs))
            plan = self.planner().plan(obs, self.ctx.arms, self.ctx.rng)
            bb[PLAN_KEY] = plan
            bb[OBSERVATION_KEY] = obs
            bb[PARTS_KEY] = {arm: g.part for arm, g in plan.grasps.items()}
            for arm, options in plan.candidates.items():
                log_grasps(self.ctx, f"/world/plan/grasp_candidates/{arm}", options, (240, 200, 60))
            self.ctx.log(f"pick: plan from '{plan.source}': direction {np.round(plan.disassembly_dir, 3).tolist()}")
        return bb[PLAN_KEY]

    def clears(self, arm: str, grasp: GraspPose, partners: dict[str, np.ndarray], poses: dict[str, np.ndarray]) -> bool:
        """Whether `grasp` leaves room once the pieces are assembled: for the other hands (`partners`: arm
        -> its TCP pose, planned or held) and for the other pieces (assembly drives them towards this
        hand). Hands and pieces expressed in the unbroken object's frame (each piece's frame is that
        frame, so this is where they will be once assembled; `poses`: `piece_poses()`) must not overlap."""
        bb = self.ctx.blackboard
        parts, shape = bb[PARTS_KEY], bb.get("imaginary", {})
        if grasp.part not in poses or any(parts[other] not in poses for other in partners):
            return True
        return clear_once_assembled(inverse(poses[grasp.part]) @ grasp.X_WG,
                                    [points for part, points in shape.items() if part != grasp.part],
                                    [inverse(poses[parts[other]]) @ X_WG for other, X_WG in partners.items()],
                                    self._assembly_sweep(arm), HAND_CLEARANCE_M)

    def _assembly_sweep(self, arm: str) -> np.ndarray:
        """`arm`'s hand offsets from where it ends assembled, relative to the other piece, on the way in
        (skills/hand.assembly_sweep; d: the plan's disassembly direction, in the object frame)."""
        plan = self.ctx.blackboard.get(PLAN_KEY)
        if plan is None:
            return np.zeros((1, 3))
        return assembly_sweep(plan.alignment[:3, :3].T @ plan.disassembly_dir, 1.0 if arm == self.ctx.arms[1] else -1.0)

    def _choose(self, active: list[str], plan: AssemblyPlan, held: dict[str, np.ndarray]
                ) -> dict[str, tuple[GraspPose, np.ndarray, np.ndarray, np.ndarray]] | str:
        """For each active arm, the next untried candidate with IK solutions for its hover, pre-grasp
        and grasp poses, such that all hands (these and the `held` ones: arm -> TCP pose) clear each
        other once assembled; if no such set exists, the next reachable candidate of each arm."""
        ctx = self.ctx
        tried = {arm: ctx.blackboard.setdefault(TRIED_KEY, {}).setdefault(arm, []) for arm in active}
        options = {arm: [(i, g) for i, planned in enumerate(plan.candidates.get(arm) or [plan.grasps[arm]])
                         if i not in tried[arm] for g in (planned, _flipped(planned))]  # x and -x grasp alike
                   for arm in active}
        reach: dict[tuple[str, int], tuple | None] = {}
        poses = self.piece_poses()

        def reachable(arm: str, k: int):
            if (arm, k) not in reach:
                reach[(arm, k)] = self._reach(arm, options[arm][k][1])
            return reach[(arm, k)]

        def pick(arms: list[str], partners: dict[str, np.ndarray], must_clear: bool) -> dict | None:
            if not arms:
                return {}
            arm, rest = arms[0], arms[1:]
            for k, (_, grasp) in enumerate(options[arm]):
                if must_clear and not self.clears(arm, grasp, partners, poses):
                    continue
                if (qs := reachable(arm, k)) is None:
                    continue
                others = pick(rest, {**partners, arm: grasp.X_WG}, must_clear)
                if others is not None:
                    return {arm: (k, grasp, *qs), **others}
            return None

        found = pick(list(active), dict(held), True) or pick(list(active), dict(held), False)
        for arm in active:  # tried: the chosen candidate, and those reachable neither way
            chosen_k = found[arm][0] if found else None
            for index in dict.fromkeys(i for i, _ in options[arm]):
                ks = [k for k, (i, _) in enumerate(options[arm]) if i == index]
                if chosen_k in ks or all(reach.get((arm, k), 0) is None for k in ks):
                    tried[arm].append(index)
        if found is None:
            empty = [arm for arm in active if not any(reachable(arm, k) for k in range(len(options[arm])))]
            return f"{', '.join(empty) or active[0]}: no reachable grasp candidate left"
        return {arm: (grasp, *qs) for arm, (_, grasp, *qs) in found.items()}

    def _reach(self, arm: str, grasp: GraspPose) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """(q_pre, q_grasp, q_hover) if the arm reaches the grasp's pre-grasp and grasp poses."""
        pre = translated(grasp.X_WG, -self.params.pregrasp_m * grasp.approach)
        q_pre = solve_ik_within_limits(self.ctx, arm, pre)
        q_grasp = None if q_pre is None else solve_ik_within_limits(self.ctx, arm, grasp.X_WG, q_pre)
        return None if q_grasp is None else (q_pre, q_grasp, self._hover(arm, pre, q_pre))

    def _hover(self, arm: str, pre: np.ndarray, q_pre: np.ndarray) -> np.ndarray:
        """The via point above the pre-grasp (so the hand comes down onto the piece, not across the table):
        `hover_z_m` above the table, else half as high; the pre-grasp itself when neither is reachable (a
        side approach close to the arm's base)."""
        top = self.ctx.cfg.scene.table.top_z
        for height in (self.params.hover_z_m, self.params.hover_z_m / 2):
            hover = pre.copy()
            hover[2, 3] = max(pre[2, 3], top + height)
            q_hover = solve_ik_within_limits(self.ctx, arm, hover, q_pre)
            if q_hover is not None:
                return q_hover
        return q_pre

    # -- execution -----------------------------------------------------------------------------------
    def run(self) -> Run:
        ctx, p = self.ctx, self.params
        grasped: dict[str, GraspPose] = ctx.blackboard.setdefault(GRASPED_KEY, {})
        for arm in list(grasped):  # a held piece can slip out while the other arm retries
            if (why := self._gap_problem(arm, "holding it through a retry")) is not None:
                ctx.log(f"pick: {why}; picking it again", "WARN")
                del grasped[arm]
                ctx.controller.set_gripper(arm, panda.GRIPPER_WIDTH_MAX)
        active = [arm for arm in ctx.arms if arm not in grasped]
        if not active:
            return Result.ok("both pieces already held")
        try:
            parts = ctx.blackboard.get(PARTS_KEY, {})
            on_table = [parts[arm] for arm in active] if grasped and all(arm in parts for arm in active) else None
            before = yield from self._settled_observation(on_table)  # a held piece may be out of view
            self._forget_stale_plan(before, active)
            plan = self._plan(before)
        except PlanningError as exc:
            return Result.fail(f"planning: {exc}")
        chosen = self._choose(active, plan, {arm: ctx.tcp_pose(arm) for arm in grasped})
        if isinstance(chosen, str):
            return Result.fail(chosen)
        log_grasps(ctx, "/world/pick/chosen", [c[0] for c in chosen.values()], (60, 220, 90), length=0.08)
        ctx.log(f"pick attempt {ctx.attempt}: " + ", ".join(
            f"{arm} at {np.round(c[0].contact_point, 3).tolist()}" for arm, c in chosen.items()))
        seen = ctx.blackboard[OBSERVATION_KEY]
        widths = {arm: pregrasp_width((seen.parts[c[0].part].points - c[0].X_WG[:3, 3]) @ c[0].X_WG[:3, :3])
                  for arm, c in chosen.items()}
        yield from ctx.gripper({arm: (widths[arm], None) for arm in active})
        if not (yield from ctx.move_joints({arm: c[3] for arm, c in chosen.items()}, p.speed)):
            return Result.fail("hover joint goal outside the joint range")
        if not (yield from ctx.move_joints({arm: c[1] for arm, c in chosen.items()}, p.speed)):
            return Result.fail("pre-grasp joint goal outside the joint range")
        if not (yield from move_or_block(ctx, {arm: c[2] for arm, c in chosen.items()}, p.approach_speed)):
            ctx.log("pick: the approach was blocked before the grasp pose; closing there", "WARN")
        failures: dict[str, str | None] = {arm: None for arm in active}
        try:
            reached = observe_parts(ctx, [plan.grasps[arm].part for arm in active])
        except PlanningError as exc:  # the hands hide a piece: the disturbance cannot be judged by camera
            ctx.log(f"pick: disturbance not checked at the grasp poses ({exc})", "WARN")
            reached = None
        for arm in active if reached is not None else ():
            part = plan.grasps[arm].part
            moved = _displacement(before, reached, part)
            failures[arm] = (f"{arm}: the approach pushed {part!r} by {moved * 100:.1f} cm"
                             if moved > p.max_disturbance_m else None)
        ctx.log("pick: TCP off the grasp pose by " + ", ".join(
            f"{arm} {np.linalg.norm(ctx.tcp_pose(arm)[:3, 3] - chosen[arm][0].X_WG[:3, 3]) * 1000:.1f} mm"
            for arm in active) + " before closing")
        yield from close_gripper(ctx, active, p.grasp_force_n)
        for arm in active:
            failures[arm] = failures[arm] or self._gap_problem(arm, "closing")
            ctx.blackboard.setdefault(TCP_AT_GRASP_KEY, {})[arm] = ctx.tcp_pose(arm)
        goals = {}
        for arm in active:
            lifted = translated(chosen[arm][0].X_WG, np.array([0.0, 0.0, p.lift_m]))
            q = solve_ik_within_limits(ctx, arm, lifted, chosen[arm][2])
            goals[arm] = q if q is not None else chosen[arm][1]
        for arm in active:
            if failures[arm] is not None:
                ctx.controller.set_gripper(arm, panda.GRIPPER_WIDTH_MAX)
                goals[arm] = chosen[arm][1]  # back to the pre-grasp, open
        yield from ctx.wait(0.2)
        yield from move_or_block(ctx, goals, p.lift_speed, accel=p.lift_accel)
        for arm in active:
            if failures[arm] is None:
                failures[arm] = self._gap_problem(arm, "lifting")
        for arm in active:
            if failures[arm] is None:
                grasped[arm] = chosen[arm][0]
        bad = {arm: why for arm, why in failures.items() if why is not None}
        for arm, why in bad.items():
            ctx.controller.set_gripper(arm, panda.GRIPPER_WIDTH_MAX)
            ctx.log(f"pick failed: {why}", "WARN")
        if bad:  # the empty hands go back to the start pose, out of the camera's view of the pieces
            yield from move_or_block(ctx, {arm: self._start_pose(arm) for arm in bad}, p.speed)
            return Result.fail("; ".join(bad.values()))
        return Result.ok(f"holding {', '.join(g.part for g in grasped.values())}")

    def _start_pose(self, arm: str) -> np.ndarray:
        return np.asarray(next(a.q0 for a in self.ctx.cfg.arms if a.name == arm), dtype=float)

    def _forget_stale_plan(self, now: Observation, active: list[str]) -> None:
        """Drop the plan (and the tried candidates) if a piece moved since it was made (a failed grasp
        nudged it), while no arm holds a piece yet (align registers a held piece from the plan's view)."""
        bb = self.ctx.blackboard
        if PLAN_KEY not in bb or len(active) < len(self.ctx.arms):
            return
        seen = bb[OBSERVATION_KEY]
        moved = max(_displacement(seen, now, bb[PARTS_KEY][arm]) for arm in active)
        if moved > self.params.replan_moved_m:
            self.ctx.log(f"pick: a piece moved {moved * 1000:.0f} mm since the plan; planning again")
            for key in (PLAN_KEY, TRIED_KEY, OBSERVATION_KEY, TABLE_REGISTRATION_KEY):
                bb.pop(key, None)

    def _settled_observation(self, only: list[str] | None = None) -> Generator[None, None, Observation]:
        """An observation (of the pieces `only`, default all) once they have come to rest (they settle
        after being dropped on the table, or after a failed grasp nudged them): two views `settle_s`
        apart that agree within 2 mm."""
        ctx, p = self.ctx, self.params
        obs = observe_parts(ctx, only)
        for _ in range(p.settle_checks):
            yield from ctx.wait(p.settle_s)
            again = observe_parts(ctx, only)
            still = all(_displacement(obs, again, n) < 0.002 for n in again.parts)
            obs = again
            if still:
                break
        return obs

    def _gap_problem(self, arm: str, when: str) -> str | None:
        width = self.ctx.state(arm).gripper_width
        if width < self.params.min_finger_gap_m:
            return f"{arm}: fingers closed to {width * 1000:.1f} mm after {when}: nothing grasped"
        return None


def _flipped(grasp: GraspPose) -> GraspPose:
    X = grasp.X_WG.copy()
    X[:3, :2] = -X[:3, :2]
    return replace(grasp, X_WG=X)


def _displacement(before: Observation, after: Observation, part: str) -> float:
    """How far the piece's visible surface moved: the median distance of the points seen now to the
    surface seen before (robust to the gripper hiding part of it, unlike the centroid)."""
    dist, _ = cKDTree(before.parts[part].points).query(after.parts[part].points)
    return float(np.median(dist))


class HeuristicPick(PickSkill):
    impl = "heuristic"

    def planner(self) -> Policy:
        return self.ctx.policy("heuristic")

    def piece_poses(self, obs: Observation | None = None) -> dict[str, np.ndarray]:
        """The pieces registered on the table (skills/piece_poses.py); a held piece carried with its hand
        since the fingers closed (a rigid grasp)."""
        bb = self.ctx.blackboard
        on_table = dict(bb.get(TABLE_REGISTRATION_KEY, {}))
        if obs is not None:
            on_table.update(register_on_table(self.ctx, obs, bb.get(IMAGINARY_NORMALS_KEY, {})))
        parts, grasped, closed = bb.get(PARTS_KEY, {}), bb.get(GRASPED_KEY, {}), bb.get(TCP_AT_GRASP_KEY, {})
        for arm in grasped:
            if parts.get(arm) in on_table and arm in closed:
                on_table[parts[arm]] = self.ctx.tcp_pose(arm) @ inverse(closed[arm]) @ on_table[parts[arm]]
        return on_table


class ServicePick(HeuristicPick):
    """The plug-in point of a learned planner: the plan request goes to the inference service."""

    impl = "service"

    def planner(self) -> Policy:
        return self.ctx.policy("service")


class OraclePick(PickSkill):
    impl = "oracle"

    def planner(self) -> Policy:
        from skills.policies.oracle import OraclePolicy

        if self.ctx.truth is None or self.ctx.blackboard.get("asset") is None:
            raise PlanningError("the oracle needs the simulator's ground truth and the scene's asset")
        bases = {arm.name: np.asarray(arm.base.xyz, dtype=float) for arm in self.ctx.cfg.arms}
        return OraclePolicy(self.ctx.truth, self.ctx.blackboard["asset"], self.ctx.cfg.scene.table.top_z, bases)

    def piece_poses(self, obs: Observation | None = None) -> dict[str, np.ndarray]:
        return self.ctx.truth.object_poses() if self.ctx.truth is not None else {}
