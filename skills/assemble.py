"""`assemble`: from the alignment poses, move both pieces towards each other along the assembly
direction (each by the alignment gap, plus `overshoot_m` to press the seams together), until contact,
a force threshold or the target; then compliant: each arm's goal becomes where it measurably is, so the
joint impedance stops pushing.

The motion is streamed: the TCP goals slide along the straight line at `speed_mps`, and a new IK goal is
handed to the trajectory generator every `replan_s` (it retargets online, so the arms do not stop between
goals). Contact is what the robot itself can feel: the external joint torque estimate (`tau_ext`) moving
more than `contact_torque_nm` away from its value at the start (the held piece's weight is in both).

`heuristic`/`service` go to the gripper poses that eq. 2 gives from the in-hand poses measured at align;
`oracle` re-reads the pieces' true in-hand poses at the start (it corrects any slip on the way)."""
from __future__ import annotations

from typing import Annotated, ClassVar

import numpy as np
import rerun as rr
from pydantic import Field

from skills.align import ALIGN_KEY, gripper_targets, piece_targets
from skills.base import Result, Run, Skill, SkillParams
from skills.pick import PARTS_KEY, inverse, solve_ik_within_limits


class AssembleParams(SkillParams):
    speed_mps: Annotated[float, Field(gt=0.0, le=0.2)] = 0.04
    overshoot_m: Annotated[float, Field(ge=0.0, le=0.03)] = 0.004
    contact_torque_nm: Annotated[float, Field(gt=0.0, le=50.0)] = 4.0
    replan_s: Annotated[float, Field(gt=0.0, le=0.5)] = 0.04
    settle_s: Annotated[float, Field(ge=0.0, le=2.0)] = 0.3


class AssembleSkill(Skill):
    skill = "assemble"
    impl: ClassVar[str] = ""
    Params = AssembleParams

    def in_hand(self, stored: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        return stored

    def run(self) -> Run:
        ctx, p = self.ctx, self.params
        state = ctx.blackboard.get(ALIGN_KEY)
        if state is None:
            return Result.fail("assemble needs the alignment (run align first)")
        M, direction, gap = state["M"], state["direction"], state["gap"]
        in_hand = self.in_hand(state["in_hand"])
        start = {arm: ctx.tcp_pose(arm) for arm in ctx.arms}
        final = gripper_targets(piece_targets(M, direction, -p.overshoot_m / 2, ctx.arms), in_hand)
        distance = max(float(np.linalg.norm(final[a][:3, 3] - start[a][:3, 3])) for a in ctx.arms)
        duration = max(distance / p.speed_mps, p.replan_s)
        ctx.recorder.log("/world/plan/assembly_motion", rr.Arrows3D(
            origins=[start[a][:3, 3] for a in ctx.arms],
            vectors=[final[a][:3, 3] - start[a][:3, 3] for a in ctx.arms], colors=[(255, 0, 255)], radii=0.002))
        # tau_ext chatters with the finger contacts: compare low-passed values to a low-passed baseline.
        filtered = {arm: self._tau(arm) for arm in ctx.arms}
        for _ in range(50):
            for arm in ctx.arms:
                filtered[arm] = 0.95 * filtered[arm] + 0.05 * self._tau(arm)
            yield
        tau0 = dict(filtered)
        t0 = ctx.time()
        seeds = {arm: ctx.state(arm).q for arm in ctx.arms}
        next_goal_at, reason = t0, ""
        while True:
            now = ctx.time()
            for arm in ctx.arms:
                filtered[arm] = 0.95 * filtered[arm] + 0.05 * self._tau(arm)
            felt = {arm: float(np.max(np.abs(filtered[arm] - tau0[arm]))) for arm in ctx.arms}
            touching = [arm for arm, f in felt.items() if f > p.contact_torque_nm]
            if touching:
                reason = f"contact felt by {', '.join(touching)} ({max(felt.values()):.1f} N*m)"
                break
            s = min(1.0, (now - t0) / duration)
            if now >= next_goal_at:
                ahead = min(1.0, (now - t0 + 2 * p.replan_s) / duration)
                for arm in ctx.arms:
                    q = solve_ik_within_limits(ctx, arm, _interpolate(start[arm], final[arm], ahead), seeds[arm])
                    if q is None:
                        return Result.fail(f"no IK solution for {arm} along the assembly line at {ahead:.0%}")
                    ctx.controller.move_to(arm, q, 1.0)
                    seeds[arm] = q
                next_goal_at = now + p.replan_s
            if s >= 1.0 and all(ctx.controller.arrived(arm, 5e-3) for arm in ctx.arms):
                reason = "reached the assembled pose"
                break
            if now - t0 > duration + 2.0:
                reason = "stopped short of the target (blocked)"
                break
            yield
        ctx.log(f"assemble: {reason}")
        for arm in ctx.arms:  # compliant: stop pushing, hold where the arm is
            ctx.controller.move_to(arm, ctx.state(arm).q, 0.5)
        yield from ctx.wait(p.settle_s)
        return Result.ok(reason)

    def _tau(self, arm: str) -> np.ndarray:
        tau = self.ctx.state(arm).tau_ext
        return np.zeros(7) if tau is None else np.asarray(tau, dtype=float)


def _interpolate(A: np.ndarray, B: np.ndarray, s: float) -> np.ndarray:
    """Position along the line, orientation by slerp."""
    from scipy.spatial.transform import Rotation, Slerp

    out = np.eye(4)
    out[:3, 3] = (1 - s) * A[:3, 3] + s * B[:3, 3]
    out[:3, :3] = Slerp([0.0, 1.0], Rotation.from_matrix([A[:3, :3], B[:3, :3]]))(s).as_matrix()
    return out


class HeuristicAssemble(AssembleSkill):
    impl = "heuristic"


class ServiceAssemble(AssembleSkill):
    impl = "service"


class OracleAssemble(AssembleSkill):
    impl = "oracle"

    def in_hand(self, stored: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        if self.ctx.truth is None:
            return stored
        poses = self.ctx.truth.object_poses()
        parts = self.ctx.blackboard[PARTS_KEY]
        return {arm: inverse(self.ctx.tcp_pose(arm)) @ poses[parts[arm]] for arm in self.ctx.arms}
