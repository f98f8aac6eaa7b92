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
`oracle` re-reads the pieces' true in-hand poses at the start (it corrects any slip on the way)."""
from __future__ import annotations

from typing import Annotated, ClassVar

import numpy as np
import rerun as rr
from pydantic import Field, model_validator
from scipy.spatial.transform import Rotation, Slerp

from skills.align import ALIGN_KEY, gripper_targets, piece_targets
from skills.base import Result, Run, Skill, SkillParams
from skills.pick import PARTS_KEY, inverse, solve_ik_within_limits

CONTACT_KEY = "assembly_contact"  # blackboard: {"arms": [...], "reason": str, "time": float, "points": [...]}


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

    @model_validator(mode="after")
    def _final_slower(self) -> "AssembleParams":
        if self.final_speed_mps > self.speed_mps:
            raise ValueError(f"final_speed_mps ({self.final_speed_mps}) must not exceed speed_mps ({self.speed_mps})")
        return self


def _unit(v: np.ndarray) -> np.ndarray:
    n = float(np.linalg.norm(v))
    return v / n if n > 1e-12 else np.zeros_like(v)


class ContactSense:
    """Per arm, two signals along the arm's direction of motion `u` (world, unit), low-passed:
    - `force`: the external force at the TCP pushing back against the motion, F = (J^T)^+ tau_ext (what the
      real Panda reports as its estimated external wrench), -F . u;
    - `lag`: how far the measured TCP trails the commanded one along u (the impedance giving way).
    `calibrate()` takes the current values as the free-motion baseline; afterwards `felt()` names the
    arms whose force or lag exceeded the baseline by its threshold for `persist_s` in a row."""

    def __init__(self, ctx, motion: dict[str, np.ndarray], force_n: float, lag_m: float, persist_s: float,
                 cutoff_hz: float = 15.0) -> None:
        self.ctx, self.motion = ctx, motion
        self.force_n, self.lag_m, self.persist_s = force_n, lag_m, persist_s
        self.alpha = 1.0 - float(np.exp(-2 * np.pi * cutoff_hz * ctx.controller.dt))
        self.force = {arm: 0.0 for arm in motion}
        self.lag = {arm: 0.0 for arm in motion}
        self.base_force = {arm: 0.0 for arm in motion}
        self.base_lag = {arm: 0.0 for arm in motion}
        self.calibrated = False
        self._over_since: dict[str, float | None] = {arm: None for arm in motion}
        self._primed = False

    def measure(self, arm: str) -> tuple[float, float]:
        """(force against the motion in N, lag along it in m) this tick, unfiltered."""
        ctx = self.ctx
        state = ctx.state(arm)
        u = self.motion[arm]
        tau = np.zeros(7) if state.tau_ext is None else np.asarray(state.tau_ext, dtype=float)
        J = ctx.kinematics.jacobian(arm, state.q)
        wrench = np.linalg.lstsq(J.T, tau, rcond=1e-3)[0]  # [torque (3), force (3)] at the TCP, world frame
        commanded = ctx.kinematics.tcp_pose(arm, ctx.controller.traj[arm].q)[:3, 3]
        measured = ctx.kinematics.tcp_pose(arm, state.q)[:3, 3]
        return float(-wrench[3:] @ u), float((commanded - measured) @ u)

    def update(self) -> None:
        for arm in self.motion:
            f, lag = self.measure(arm)
            if not self._primed:
                self.force[arm], self.lag[arm] = f, lag
            else:
                self.force[arm] += self.alpha * (f - self.force[arm])
                self.lag[arm] += self.alpha * (lag - self.lag[arm])
        self._primed = True

    def calibrate(self) -> None:
        self.base_force, self.base_lag = dict(self.force), dict(self.lag)
        self.calibrated = True

    def excess(self, arm: str) -> tuple[float, float]:
        return self.force[arm] - self.base_force[arm], self.lag[arm] - self.base_lag[arm]

    def felt(self) -> dict[str, str]:
        """arm -> what it felt, for the arms whose contact has lasted `persist_s`."""
        if not self.calibrated:
            return {}
        now, out = self.ctx.time(), {}
        for arm in self.motion:
            df, dl = self.excess(arm)
            if df > self.force_n or dl > self.lag_m:
                since = self._over_since[arm]
                self._over_since[arm] = since = now if since is None else since
                if now - since >= self.persist_s:
                    out[arm] = f"{df:+.1f} N against the motion, TCP {dl * 1000:+.1f} mm behind"
            else:
                self._over_since[arm] = None
        return out


def travelled(t: float, distance: float, speed: float, final_speed: float, final_m: float) -> float:
    """Distance along the line after `t` s: `speed` until `final_m` before the end, then `final_speed`."""
    fast = max(0.0, distance - final_m)
    if t * speed <= fast:
        return t * speed
    return min(distance, fast + (t - fast / speed) * final_speed)


def motion_duration(distance: float, speed: float, final_speed: float, final_m: float) -> float:
    fast = max(0.0, distance - final_m)
    return fast / speed + (distance - fast) / final_speed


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
        M, direction = state["M"], state["direction"]
        in_hand = self.in_hand(state["in_hand"])
        start = {arm: ctx.tcp_pose(arm) for arm in ctx.arms}
        final = gripper_targets(piece_targets(M, direction, -p.overshoot_m / 2, ctx.arms), in_hand)
        lines = {arm: final[arm][:3, 3] - start[arm][:3, 3] for arm in ctx.arms}
        distance = {arm: float(np.linalg.norm(v)) for arm, v in lines.items()}
        longest = max(distance.values())
        if longest < 1e-4:
            return Result.ok("already at the assembled pose")
        duration = motion_duration(longest, p.speed_mps, p.final_speed_mps, p.final_approach_m)
        self._log_plan(start, final)
        sense = ContactSense(ctx, {arm: _unit(v) for arm, v in lines.items()}, p.contact_force_n, p.contact_lag_m,
                             p.contact_persist_s)
        t0 = ctx.time()
        seeds = {arm: ctx.state(arm).q for arm in ctx.arms}
        next_goal_at, reason = t0, ""
        while True:
            now = ctx.time()
            sense.update()
            self._log_signals(sense)
            if not sense.calibrated and now - t0 >= min(p.baseline_s, 0.5 * duration):
                sense.calibrate()
            touching = sense.felt()
            if touching:
                reason = "contact felt by " + "; ".join(f"{arm} ({why})" for arm, why in touching.items())
                break
            if now >= next_goal_at:
                along = travelled(now - t0 + p.lead_s, longest, p.speed_mps, p.final_speed_mps, p.final_approach_m)
                s = along / longest
                goals = {arm: solve_ik_within_limits(ctx, arm, _interpolate(start[arm], final[arm], s), seeds[arm])
                         for arm in ctx.arms}
                stuck = [arm for arm, q in goals.items() if q is None]
                if stuck:  # the pieces stay where they got to; the verdict judges how close that is
                    reason = f"no IK solution for {', '.join(stuck)} along the assembly line past {s:.0%}"
                    break
                for arm, q in goals.items():
                    ctx.controller.move_to(arm, q, 1.0)
                seeds = goals
                next_goal_at = now + p.replan_s
            if now - t0 >= duration and all(ctx.controller.arrived(arm, 5e-3) for arm in ctx.arms):
                reason = "reached the assembled pose (no contact felt)"
                break
            if now - t0 > duration + 1.0:
                reason = "stopped short of the target (blocked, no contact felt)"
                break
            yield
        moved = {arm: float((ctx.tcp_pose(arm)[:3, 3] - start[arm][:3, 3]) @ sense.motion[arm]) for arm in ctx.arms}
        reason += "; moved " + ", ".join(f"{arm} {m * 100:.1f}/{distance[arm] * 100:.1f} cm" for arm, m in moved.items())
        ctx.log(f"assemble: {reason}")
        if "contact" in reason:
            self._log_contact(touching)
        for arm in ctx.arms:  # compliant: stop pushing, hold where the arm is
            ctx.controller.move_to(arm, ctx.state(arm).q, 0.5)
        yield from ctx.wait(p.settle_s)
        return Result.ok(reason)

    # -- the record ----------------------------------------------------------------------------------
    def _log_plan(self, start: dict[str, np.ndarray], final: dict[str, np.ndarray]) -> None:
        self.ctx.recorder.log("/world/plan/assembly_motion", rr.Arrows3D(
            origins=[start[a][:3, 3] for a in self.ctx.arms],
            vectors=[final[a][:3, 3] - start[a][:3, 3] for a in self.ctx.arms], colors=[(255, 0, 255)], radii=0.002))

    def _log_signals(self, sense: ContactSense) -> None:
        for arm in self.ctx.arms:
            self.ctx.recorder.scalars(f"/task/assemble/{arm}/force_against_motion_n", sense.force[arm])
            self.ctx.recorder.scalars(f"/task/assemble/{arm}/tcp_lag_mm", 1000 * sense.lag[arm])

    def _log_contact(self, touching: dict[str, str]) -> None:
        ctx = self.ctx
        points = {arm: ctx.tcp_pose(arm)[:3, 3] for arm in ctx.arms}
        centre = np.mean(list(points.values()), axis=0)
        ctx.blackboard[CONTACT_KEY] = {"arms": list(touching), "time": ctx.time(), "point": centre.tolist()}
        ctx.recorder.log("/world/events/contact", rr.Points3D([centre], radii=0.012, colors=[(255, 40, 40)],
                                                              labels=[f"contact: {', '.join(touching)}"]))
        ctx.recorder.log("/world/events/contact_tcp", rr.Points3D([points[a] for a in touching], radii=0.008,
                                                                  colors=[(255, 140, 0)]))


def _interpolate(A: np.ndarray, B: np.ndarray, s: float) -> np.ndarray:
    """Position along the line, orientation by slerp."""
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
