"""`align`: carry both held pieces to the alignment poses: the assembled object at the plan's alignment
pose M, each piece moved `gap_m` back along the disassembly direction (piece 1 by -gap, piece 2 by +gap),
so the seams face each other across a gap.

Each gripper's target follows paper eq. 2 from the pose of the piece in the hand, measured after the
grasp, not from the pose the grasp was planned for: g_align = (T(+-gap d) M) X_G_P^-1, where X_G_P is
the piece's model frame in the gripper frame. `heuristic`/`service` measure it with the camera (ICP of the
piece's imaginary-shape part onto its observed cloud, seeded by the latest measurement, at first the
registration on the table, carried through the measured hand motion, and searched for around that pose
when the residual says the piece slipped); `oracle` reads it from the simulator. If the poses cannot be reached,
the assembled object is turned about the disassembly direction (which keeps the seams facing along the
line between the robots), then also moved lower, higher, further from or nearer to the arms' bases,
until both arms have IK solutions, there and at the assembled pose, with the arms, the hands and each
arm and the other piece clear of each other at both (skills/arm_clearance.py). Failing that, the first
pose reached at both; else the first reached at the gap (`assemble` then goes along the line as far as
the arms reach). The pieces are carried first to `standoff_m` further apart, then together along the
line, so the two arms' joint-space motions do not sweep a hand through the other piece.

A held piece turns in the hand while it is carried (friction grasps, no locking: the accelerations of the
carry turn it about the fingers' line by tens of degrees on a rim grasp). So after the carry the in-hand
pose is measured again and, while the piece's pose misses its target by more than `correct_m` /
`correct_deg`, the gripper goes to the target eq. 2 gives for the new in-hand pose (slowly, so the
correction does not turn it again), up to `corrections` times. `assemble` starts from the last
measurement."""
from __future__ import annotations

from typing import Annotated, ClassVar, Generator, Literal

import numpy as np
import rerun as rr
from pydantic import Field

from perception.observation import PartCloud
from perception.registration import Model, register, register_near
from skills.arm_clearance import chain_segments, clash
from skills.geometry import pose_error, rotation_about
from skills.base import Result, Run, Skill, SkillParams
from skills.pick import (GRASPED_KEY, IMAGINARY_NORMALS_KEY, OBSERVATION_KEY, PARTS_KEY, PLAN_KEY, TCP_AT_GRASP_KEY, inverse,
                         camera_frame, move_or_block, observe_parts, solve_ik_within_limits, translated)
from skills.piece_poses import register_on_table
from skills.plan import AssemblyPlan
from skills.policy import PlanningError

ALIGN_KEY = "alignment"  # blackboard: AlignmentState
IN_HAND_KEY = "in_hand_measured"  # blackboard: arm -> (TCP pose at its grasp, the latest measured X_G_P)
ROLLS_DEG = (0, 30, -30, 60, -60, 90, -90, 120, -120, 150, -150, 180)
SHIFTS_M = ((0.0, 0.0, 0.0), (0.0, 0.0, -0.08), (0.1, 0.0, 0.0), (0.1, 0.0, -0.08), (0.0, 0.0, 0.08),
            (-0.1, 0.0, 0.0), (0.1, 0.0, 0.08), (0.2, 0.0, 0.0))  # the pose moved, if unreachable


def turned_about(M: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    """M turned by `angle` about the line through M's origin along `axis`."""
    out = M.copy()
    out[:3, :3] = rotation_about(axis, angle) @ M[:3, :3]
    return out


def piece_targets(M: np.ndarray, direction: np.ndarray, gap: float, arms: tuple[str, str]) -> dict[str, np.ndarray]:
    """World poses of the pieces' model frames at the alignment: piece 1 at -gap, piece 2 at +gap along d."""
    return {arms[0]: translated(M, -gap * direction), arms[1]: translated(M, gap * direction)}


def gripper_targets(pieces: dict[str, np.ndarray], in_hand: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Paper eq. 2: the gripper pose that puts the held piece (X_G_P) at its target pose."""
    return {arm: X_WP @ inverse(in_hand[arm]) for arm, X_WP in pieces.items()}


class AlignParams(SkillParams):
    gap_m: Annotated[float, Field(ge=0.0, le=0.3)] = 0.05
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

    def run(self) -> Run:
        ctx, p = self.ctx, self.params
        plan: AssemblyPlan | None = ctx.blackboard.get(PLAN_KEY)
        grasped = ctx.blackboard.get(GRASPED_KEY, {})
        if plan is None or set(grasped) != set(ctx.arms):
            return Result.fail("align needs both pieces held (run pick first)")
        parts = ctx.blackboard[PARTS_KEY]
        try:
            in_hand = self.measure_in_hand(parts)
        except PlanningError as exc:
            return Result.fail(f"measuring the pieces in the hands: {exc}")
        direction = plan.disassembly_dir / np.linalg.norm(plan.disassembly_dir)
        found = self._reachable_alignment(plan.alignment, direction, in_hand)
        if found is None:
            return Result.fail(f"no IK solution for the alignment poses (turned by {list(ROLLS_DEG)} deg, "
                               f"moved by {SHIFTS_M} m)")
        M, roll, targets, goals = found
        self._log(M, direction, targets)
        if (via := self._standoff(M, direction, in_hand, goals)) is not None:
            yield from move_or_block(ctx, via, p.speed, accel=p.carry_accel)
        if not (yield from move_or_block(ctx, goals, p.speed, accel=p.carry_accel)):
            ctx.log("align: an arm stopped short of its alignment pose (held back by contact)", "WARN")
        yield from ctx.wait(p.settle_s)
        if dropped := self._dropped():
            return Result.fail(f"{', '.join(dropped)} lost its piece on the way to the alignment pose")
        M, roll, in_hand = yield from self._correct(parts, plan.alignment, direction, M, roll, in_hand)
        if dropped := self._dropped():
            return Result.fail(f"{', '.join(dropped)} lost its piece while correcting the alignment pose")
        ctx.blackboard[ALIGN_KEY] = {"M": M, "direction": direction, "in_hand": in_hand, "gap": p.gap_m,
                                     "roll_deg": roll}
        return Result.ok(f"aligned (turned {roll} deg about the direction)")

    def _standoff(self, M: np.ndarray, direction: np.ndarray, in_hand: dict[str, np.ndarray],
                  goals: dict[str, np.ndarray]) -> dict[str, np.ndarray] | None:
        """Joint goals with the pieces `standoff_m` further apart along the direction than at the
        alignment pose, or None if an arm cannot reach them. Carried there first, the pieces and hands
        come together along the line between them, not across each other's paths (two joint-space
        motions from the table to the alignment pose can sweep one hand through the other piece)."""
        if self.params.standoff_m <= 0.0:
            return None
        apart = gripper_targets(piece_targets(M, direction, self.params.gap_m + self.params.standoff_m,
                                              self.ctx.arms), in_hand)
        via = {arm: solve_ik_within_limits(self.ctx, arm, X, goals[arm]) for arm, X in apart.items()}
        return via if all(q is not None for q in via.values()) else None

    def _reachable_alignment(self, planned: np.ndarray, direction: np.ndarray, in_hand: dict[str, np.ndarray],
                             ) -> tuple[np.ndarray, float, dict[str, np.ndarray], dict[str, np.ndarray]] | None:
        """(M, roll, gripper targets, joint goals): the planned alignment pose, else the first turned /
        moved one both arms reach, there and at the assembled pose, without the arms, the hands or an
        arm and the other piece meeting at either (skills/arm_clearance.py); failing that, the first
        reached at both, then the first reached at the gap."""
        ctx = self.ctx
        assemblable = reachable = None  # fallbacks: reached at both poses (something meets); at the gap only
        clashes: dict[str, int] = {}
        for offset, roll in [(o, r) for o in SHIFTS_M for r in ROLLS_DEG]:
            M = translated(turned_about(planned, direction, np.radians(roll)), np.asarray(offset))
            targets = gripper_targets(piece_targets(M, direction, self.params.gap_m, ctx.arms), in_hand)
            goals = {arm: solve_ik_within_limits(ctx, arm, X) for arm, X in targets.items()}
            if any(q is None for q in goals.values()):
                continue
            reachable = reachable or (M, roll, targets, goals)
            if (assembled := self._assembled_goals(M, direction, in_hand, goals)) is None:
                continue
            assemblable = assemblable or (M, roll, targets, goals)
            why = self._clash(M, direction, goals, self.params.gap_m) or self._clash(M, direction, assembled, 0.0)
            if why is None:
                return M, roll, targets, goals
            clashes[why] = clashes.get(why, 0) + 1
        if clashes:
            ctx.log("align: at every alignment pose both arms reach, something meets (" +
                    ", ".join(f"{why}: {n}" for why, n in clashes.items()) + ")", "WARN")
        if assemblable is None and reachable is not None:
            ctx.log("align: no alignment pose lets both arms reach the assembled pose; taking one reached at the gap",
                    "WARN")
        return assemblable or reachable

    def _clash(self, M: np.ndarray, direction: np.ndarray, goals: dict[str, np.ndarray], gap: float) -> str | None:
        """What meets with the arms at `goals`, the pieces `gap` from assembled (None: all clear)."""
        ctx = self.ctx
        shape, parts = ctx.blackboard.get("imaginary", {}), ctx.blackboard[PARTS_KEY]
        pieces = piece_targets(M, direction, gap, ctx.arms)
        held = {arm: (shape[parts[arm]][::4] @ X[:3, :3].T + X[:3, 3]) if parts[arm] in shape else np.zeros((0, 3))
                for arm, X in pieces.items()}
        segments = {arm: chain_segments(ctx.kinematics.link_poses(arm, q)) for arm, q in goals.items()}
        tcps = {arm: ctx.kinematics.tcp_pose(arm, q) for arm, q in goals.items()}
        return clash(segments, tcps, held, self.params.clearance_m)

    def _correct(self, parts: dict[str, str], planned: np.ndarray, direction: np.ndarray, M: np.ndarray,
                 roll: float, in_hand: dict[str, np.ndarray]) -> Generator[None, None, tuple]:
        """Measure the in-hand poses again and move the grippers until the pieces sit at their targets
        (at M, else at the first reachable turned / moved alignment pose); returns (M, roll, in-hand poses)."""
        ctx, p = self.ctx, self.params
        for _ in range(p.corrections):
            try:
                again = self.measure_in_hand(parts)
            except PlanningError as exc:
                ctx.log(f"align: no correction ({exc})", "WARN")
                break
            pieces = piece_targets(M, direction, p.gap_m, ctx.arms)
            misses = {arm: pose_error(ctx.tcp_pose(arm) @ again[arm], pieces[arm]) for arm in ctx.arms}
            ctx.log("align: pieces off their targets by " + ", ".join(
                f"{arm} {dp * 1000:.1f} mm {dq:.1f} deg" for arm, (dp, dq) in misses.items()))
            in_hand = again
            if all(dp <= p.correct_m and dq <= p.correct_deg for dp, dq in misses.values()):
                break
            goals = {arm: solve_ik_within_limits(ctx, arm, X) for arm, X in gripper_targets(pieces, again).items()}
            if any(q is None for q in goals.values()) or self._assembled_goals(M, direction, again, goals) is None:
                found = self._reachable_alignment(planned, direction, again)
                if found is None:
                    ctx.log("align: no corrected alignment pose has an IK solution; keeping this one", "WARN")
                    break
                M, roll, _, goals = found
            yield from move_or_block(ctx, goals, p.correction_speed, accel=p.carry_accel)
            yield from ctx.wait(p.settle_s)
            if self._dropped():
                break
        return M, roll, in_hand

    def _dropped(self) -> list[str]:
        return [arm for arm in self.ctx.arms if self.ctx.state(arm).gripper_width < 0.002]

    def _assembled_goals(self, M: np.ndarray, direction: np.ndarray, in_hand: dict[str, np.ndarray],
                         goals: dict[str, np.ndarray]) -> dict[str, np.ndarray] | None:
        """Joint goals at the assembled pose (the end of `assemble`'s line), IK seeded from `goals`, or
        None if an arm cannot reach it."""
        assembled = gripper_targets(piece_targets(M, direction, 0.0, self.ctx.arms), in_hand)
        out = {arm: solve_ik_within_limits(self.ctx, arm, X, goals[arm]) for arm, X in assembled.items()}
        return out if all(q is not None for q in out.values()) else None

    def _log(self, M: np.ndarray, direction: np.ndarray, targets: dict[str, np.ndarray]) -> None:
        rec = self.ctx.recorder
        origin = M[:3, 3]
        rec.log("/world/plan/assembly_direction", rr.Arrows3D(origins=[origin - 0.1 * direction],
                                                              vectors=[0.2 * direction], colors=[(255, 0, 255)],
                                                              radii=0.003))
        for arm, X in targets.items():
            rec.log(f"/world/plan/alignment_target/{arm}",
                    rr.Arrows3D(origins=[X[:3, 3]] * 3, vectors=(0.05 * X[:3, :3].T).tolist(),
                                colors=[(255, 0, 0), (0, 255, 0), (0, 0, 255)], radii=0.002))
        self.ctx.log(f"align: targets {', '.join(f'{a} {np.round(X[:3, 3], 3).tolist()}' for a, X in targets.items())}")


class HeuristicAlign(AlignSkill):
    impl = "heuristic"

    def measure_in_hand(self, parts: dict[str, str]) -> dict[str, np.ndarray]:
        ctx, p = self.ctx, self.params
        bb = ctx.blackboard
        first = bb.get(OBSERVATION_KEY)
        imaginary = bb.get("imaginary", {})
        if first is None or not all(part in imaginary for part in parts.values()):
            raise PlanningError("no first observation / imaginary shape on the blackboard")
        normals = bb.get(IMAGINARY_NORMALS_KEY, {})
        on_table = register_on_table(ctx, first, normals)  # kept from pick, else registered now
        views = self._views(list(parts.values())) if p.in_hand_from == "camera" else {}
        last = bb.setdefault(IN_HAND_KEY, {})
        out = {}
        for arm, part in parts.items():
            model = Model(imaginary[part], normals.get(part))
            tcp_grasp = bb[TCP_AT_GRASP_KEY][arm]
            # the latest measurement of this grasp, else the registration on the table, carried with the hand
            grasp, X_GP = last.get(arm, (None, None))
            if grasp is None or not np.array_equal(grasp, tcp_grasp):
                X_GP = inverse(tcp_grasp) @ on_table[part]
            out[arm] = X_GP
            if (seen := views.get(part)) is None:
                continue
            guess = ctx.tcp_pose(arm) @ X_GP
            X_WP, rms = register(seen.points, model, guess, observed_normals=seen.normals)
            if rms > p.max_icp_rms_m:  # the piece slipped in the hand: search around the carried pose
                X_WP, rms = register_near(seen.points, model, guess, observed_normals=seen.normals)
            if rms > p.max_icp_rms_m:  # the view does not fit (the hand hides too much): keep the carried pose
                ctx.log(f"align: {part!r} in {arm}'s hand: registration residual {rms * 1000:.1f} mm > max_icp_rms_m "
                        f"{p.max_icp_rms_m * 1000:.1f} mm; in-hand pose carried with the hand", "WARN")
                continue
            out[arm] = inverse(ctx.tcp_pose(arm)) @ X_WP
            last[arm] = (tcp_grasp, out[arm])
        return out

    def _views(self, parts: list[str]) -> dict[str, PartCloud]:
        """part -> what the camera sees of it now; a piece its hand hides is left out (its pose is then
        carried with the hand: paper eq. 2 with a rigid grasp)."""
        frame = camera_frame(self.ctx)
        try:
            return dict(observe_parts(self.ctx, frame=frame).parts)
        except PlanningError:
            pass
        views = {}
        for part in parts:
            try:
                views[part] = observe_parts(self.ctx, [part], frame).parts[part]
            except PlanningError as exc:
                self.ctx.log(f"align: in-hand pose of {part!r} carried with the hand ({exc})", "WARN")
        return views


class ServiceAlign(HeuristicAlign):
    """The same measurement and eq. 2; the plan (M, direction) came from the inference service at pick."""

    impl = "service"


class OracleAlign(AlignSkill):
    impl = "oracle"

    def measure_in_hand(self, parts: dict[str, str]) -> dict[str, np.ndarray]:
        if self.ctx.truth is None:
            raise PlanningError("the oracle needs the simulator's ground truth")
        poses = self.ctx.truth.object_poses()
        return {arm: inverse(self.ctx.tcp_pose(arm)) @ poses[part] for arm, part in parts.items()}
