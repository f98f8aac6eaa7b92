"""`move`: joint or Cartesian goals for one or both arms, then gripper commands."""
from __future__ import annotations

from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Field, model_validator

from hw.config import Pose
from hw.panda import limits as panda
from skills.base import GripperForceN, Result, Run, Skill, SkillParams
from skills.motion import move_grippers, move_joints


class ArmGoal(SkillParams):
    joints: Annotated[list[float], Field(min_length=7, max_length=7)] | None = None
    named: Literal["ready", "initial"] | None = None
    tcp: Pose | None = None  # world-frame TCP pose
    gripper: Literal["open", "close"] | Annotated[float, Field(ge=0.0, le=panda.GRIPPER_WIDTH_MAX)] | None = None
    gripper_force_n: GripperForceN | None = None

    @model_validator(mode="after")
    def _one_motion(self) -> "ArmGoal":
        given = [k for k in ("joints", "named", "tcp") if getattr(self, k) is not None]
        if len(given) > 1:
            raise ValueError(f"give at most one of joints / named / tcp (got {', '.join(given)})")
        if self.joints is not None:
            for i, (v, lo, hi) in enumerate(zip(self.joints, panda.Q_MIN, panda.Q_MAX)):
                if not lo <= v <= hi:
                    raise ValueError(f"joints[{i}] = {v} is outside the Panda's range [{lo}, {hi}]")
        return self


class MoveParams(SkillParams):
    arms: dict[str, ArmGoal]
    speed: Annotated[float, Field(gt=0.0, le=1.0)] = 1.0


class MoveSkill(Skill):
    skill = "move"
    impl = "default"
    Params = MoveParams

    @classmethod
    def check_params(cls, params: MoveParams, cfg: Any) -> MoveParams | str:
        unknown = set(params.arms) - set(cfg.arm_names)
        if unknown:
            return f"unknown arm(s) {sorted(unknown)}; the arms are {list(cfg.arm_names)}"
        return params

    def run(self) -> Run:
        ctx, p = self.ctx, self.params
        joint_goals: dict[str, np.ndarray] = {}
        for arm, goal in p.arms.items():
            if goal.joints is not None:
                joint_goals[arm] = np.array(goal.joints)
            elif goal.named == "ready":
                joint_goals[arm] = panda.Q_READY.copy()
            elif goal.named == "initial":
                joint_goals[arm] = np.array(ctx.cfg.arm(arm).q0)
            elif goal.tcp is not None:
                q = ctx.solve_ik(arm, goal.tcp.matrix())
                if q is None:
                    return Result.fail(f"no IK solution for {arm} TCP at {goal.tcp.xyz}")
                joint_goals[arm] = q
        if joint_goals and not (yield from move_joints(ctx, joint_goals, p.speed)):
            return Result.fail("joint goal outside the joint range")
        grips = {
            arm: (panda.GRIPPER_WIDTH_MAX if g.gripper == "open" else 0.0 if g.gripper == "close" else g.gripper,
                  g.gripper_force_n)
            for arm, g in p.arms.items()
            if g.gripper is not None
        }
        if grips:
            yield from move_grippers(ctx, grips)
        return Result.ok(f"moved {', '.join(p.arms)}")
