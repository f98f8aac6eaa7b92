"""`assemble`: from the alignment poses, move both pieces towards each other along the assembly
direction, each by the alignment gap plus `overshoot_m / 2` (to press the seams together), until contact
is felt or the target is reached; then compliant: each arm's goal becomes where it measurably is, so the
joint impedance stops pushing.

The motion is streamed: the TCP goals slide along the straight line (fast over the free part of the gap,
slow over the last `final_approach_m`, where contact is expected), and every `replan_s` a new IK goal a
little ahead is handed to the trajectory generator (it retargets online).

Contact is what the robot itself can feel (`ContactSense`): the external force at the TCP against the
motion, estimated from the joint torques, or the TCP lagging its commanded pose, each compared with what
it was while the pieces moved freely at the start of the approach (the held piece's weight, its inertia
and the grasp are in both), and only if it lasts `contact_persist_s`.

`heuristic`/`service` go to the gripper poses that eq. 2 gives from the in-hand poses measured at align;
`oracle` re-reads the pieces' true in-hand poses at the start (it corrects any slip on the way). Where the
table holds a piece (skills/pick/rest.py), the other arm alone pushes its piece onto it, the whole
overshoot; the oracle re-reads where the piece on the table lies."""
from __future__ import annotations

from typing import Annotated, ClassVar

import numpy as np
from pydantic import Field, model_validator

from skills.align.targets import direction_at, gripper_targets, piece_targets
from skills.assemble.contact import ContactSense
from skills.assemble.draw import log_baseline, log_contact, log_plan, log_signals
from skills.assemble.line import motion_duration, travelled
from skills.base import Result, Run, Skill, SkillParams
from skills.geometry import interpolated, inverse, unit_or_zero
from skills.motion import Reaction, stream_tcp
from skills.task_state import Alignment


class AssembleParams(SkillParams):
    speed_mps: Annotated[float, Field(gt=0.0, le=0.2)] = 0.05
    final_speed_mps: Annotated[float, Field(gt=0.0, le=0.1)] = 0.012
    final_approach_m: Annotated[float, Field(ge=0.0, le=0.1)] = 0.015
    overshoot_m: Annotated[float, Field(ge=0.0, le=0.03)] = 0.006
    contact_force_n: Annotated[float, Field(gt=0.0, le=100.0)] = 6.0
    contact_lag_m: Annotated[float, Field(gt=0.0, le=0.05)] = 0.004
    contact_persist_s: Annotated[float, Field(ge=0.0, le=0.5)] = 0.04
    baseline_s: Annotated[float, Field(gt=0.0, le=1.0)] = 0.15
    replan_s: Annotated[float, Field(gt=0.0, le=0.2)] = 0.01
    lead_s: Annotated[float, Field(gt=0.0, le=0.5)] = 0.03
    settle_s: Annotated[float, Field(ge=0.0, le=2.0)] = 0.3
    # A fraction of the acceleration and jerk limits: the pieces are held in friction grasps (align's carry_accel).
    accel: Annotated[float, Field(gt=0.0, le=1.0)] = 0.15

    @model_validator(mode="after")
    def _final_slower(self) -> "AssembleParams":
        if self.final_speed_mps > self.speed_mps:
            raise ValueError(f"final_speed_mps ({self.final_speed_mps}) must not exceed speed_mps ({self.speed_mps})")
        return self


class AssembleSkill(Skill):
    skill = "assemble"
    impl: ClassVar[str] = ""
    Params = AssembleParams

    def in_hand(self, stored: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        return stored

    def resting(self, alignment: Alignment) -> tuple[np.ndarray, np.ndarray]:
        """(M, direction) where the table holds a piece: where `align` measured it."""
        return alignment.M, alignment.direction

    def run(self) -> Run:
        ctx, p = self.ctx, self.params
        alignment = ctx.task.alignment
        if alignment is None:
            return Result.fail("assemble needs the alignment (run align first)")
        M, direction = self.resting(alignment) if ctx.task.resting else (alignment.M, alignment.direction)
        in_hand = self.in_hand(alignment.in_hand)
        arms = ctx.task.moving(ctx.arms)
        start = {arm: ctx.tcp_pose(arm) for arm in arms}
        final = gripper_targets(piece_targets(M, direction, -p.overshoot_m / 2, ctx.arms, ctx.task.resting), in_hand)
        lines = {arm: final[arm][:3, 3] - start[arm][:3, 3] for arm in arms}
        distance = {arm: float(np.linalg.norm(v)) for arm, v in lines.items()}
        longest = max(distance.values())
        if longest < 1e-4:
            return Result.ok("already at the assembled pose")
        duration = motion_duration(longest, p.speed_mps, p.final_speed_mps, p.final_approach_m)
        log_plan(ctx, start, final)
        sense = ContactSense(ctx, {arm: unit_or_zero(v) for arm, v in lines.items()}, p.contact_force_n,
                             p.contact_lag_m, p.contact_persist_s)
        touching: dict[str, str] = {}

        def along(elapsed_s: float) -> float:
            """The fraction of the line the goals are at (`lead_s` ahead of now)."""
            return travelled(elapsed_s + p.lead_s, longest, p.speed_mps, p.final_speed_mps, p.final_approach_m) / longest

        def contact(elapsed_s: float) -> str:
            nonlocal touching
            sense.update()
            log_signals(ctx, sense)
            if not sense.calibrated and elapsed_s >= min(p.baseline_s, 0.5 * duration):
                sense.calibrate()
                log_baseline(ctx, sense)
            touching = sense.felt()
            return "contact felt by " + "; ".join(f"{arm} ({why})" for arm, why in touching.items()) if touching else ""

        def reached(elapsed_s: float) -> str:
            arrived = elapsed_s >= duration and all(ctx.arrived(arm, 5e-3) for arm in arms)
            return "reached the assembled pose (no contact felt)" if arrived else ""

        def overdue(elapsed_s: float) -> str:
            return "stopped short of the target (blocked, no contact felt)" if elapsed_s > duration + 1.0 else ""

        def unreachable(stuck: list[str], elapsed_s: float) -> str:
            # the pieces stay where they got to; the verdict judges how close that is
            return f"no IK solution for {', '.join(stuck)} along the assembly line past {along(elapsed_s):.0%}"

        reason = yield from stream_tcp(
            ctx, arms, lambda elapsed_s: {arm: interpolated(start[arm], final[arm], along(elapsed_s)) for arm in arms},
            p.replan_s, [Reaction(contact)], [Reaction(reached), Reaction(overdue)], unreachable, accel=p.accel)
        moved = {arm: float((ctx.tcp_pose(arm)[:3, 3] - start[arm][:3, 3]) @ sense.motion[arm]) for arm in arms}
        reason += "; moved " + ", ".join(f"{arm} {m * 100:.1f}/{distance[arm] * 100:.1f} cm" for arm, m in moved.items())
        ctx.log(f"assemble: {reason}")
        if "contact" in reason:
            log_contact(ctx, touching)
        yield from ctx.wait(p.settle_s)
        return Result.ok(reason)


class HeuristicAssemble(AssembleSkill):
    impl = "heuristic"


class ServiceAssemble(AssembleSkill):
    impl = "service"


class LearnedAssemble(AssembleSkill):
    """The push along the learned plan's disassembly direction (made at pick)."""

    impl = "learned"


class OracleAssemble(AssembleSkill):
    impl = "oracle"
    uses_truth = True

    def in_hand(self, stored: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        if self.ctx.truth is None:
            return stored
        poses = self.ctx.truth.object_poses()
        parts = self.ctx.task.parts
        return {arm: inverse(self.ctx.tcp_pose(arm)) @ poses[parts[arm]] for arm in self.ctx.task.moving(self.ctx.arms)}

    def resting(self, alignment: Alignment) -> tuple[np.ndarray, np.ndarray]:
        """Where the piece on the table truly lies now (the approach may have nudged it)."""
        if self.ctx.truth is None:
            return super().resting(alignment)
        (part,) = self.ctx.task.resting.values()
        M = self.ctx.truth.object_poses()[part]
        return M, direction_at(alignment.M, alignment.direction, M)
