"""How `assemble` draws its push in the recording: the planned lines, the contact signals, the contact."""
from __future__ import annotations

import numpy as np
import rerun as rr

from skills.assemble.contact import ContactSense
from skills.context import SkillContext


def log_plan(ctx: SkillContext, start: dict[str, np.ndarray], final: dict[str, np.ndarray]) -> None:
    ctx.recorder.log("/world/plan/assembly_motion", rr.Arrows3D(
        origins=[start[a][:3, 3] for a in start],
        vectors=[final[a][:3, 3] - start[a][:3, 3] for a in start], colors=[(255, 0, 255)], radii=0.002))


def log_signals(ctx: SkillContext, sense: ContactSense) -> None:
    for arm in sense.motion:
        ctx.recorder.scalars(f"/task/assemble/{arm}/force_against_motion_n", sense.force[arm])
        ctx.recorder.scalars(f"/task/assemble/{arm}/tcp_lag_mm", 1000 * sense.lag[arm])


def log_baseline(ctx: SkillContext, sense: ContactSense) -> None:
    """The free-motion baseline the contact thresholds are counted from (for `runtime review`)."""
    for arm in sense.motion:
        ctx.recorder.scalars(f"/task/assemble/{arm}/force_baseline_n", sense.base_force[arm])
        ctx.recorder.scalars(f"/task/assemble/{arm}/tcp_lag_baseline_mm", 1000 * sense.base_lag[arm])


def log_contact(ctx: SkillContext, touching: dict[str, str]) -> None:
    """Where the arms felt the contact: between the TCPs, and at each arm that felt it."""
    points = {arm: ctx.tcp_pose(arm)[:3, 3] for arm in ctx.task.moving(ctx.arms)}
    centre = np.mean(list(points.values()), axis=0)
    ctx.recorder.log("/world/events/contact", rr.Points3D([centre], radii=0.012, colors=[(255, 40, 40)],
                                                          labels=[f"contact: {', '.join(touching)}"]))
    ctx.recorder.log("/world/events/contact_tcp", rr.Points3D([points[a] for a in touching], radii=0.008,
                                                              colors=[(255, 140, 0)]))
