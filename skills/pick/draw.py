"""How `pick` draws grasps in the recording."""
from __future__ import annotations

import numpy as np
import rerun as rr

from models.plan import GraspPose
from skills.context import SkillContext


def log_grasps(ctx: SkillContext, path: str, grasps: list[GraspPose], colour: tuple[int, int, int],
               length: float = 0.05) -> None:
    """Draw grasps as approach arrows (ending at the TCP) and x-axis ticks."""
    if not grasps:
        return
    tcp = np.array([g.X_WG[:3, 3] for g in grasps])
    approach = np.array([g.approach for g in grasps])
    ctx.recorder.log(f"{path}/approach", rr.Arrows3D(origins=tcp - length * approach, vectors=length * approach,
                                                    colors=[colour], radii=0.002))
    ctx.recorder.log(f"{path}/x_axis", rr.Arrows3D(origins=tcp, vectors=0.02 * np.array([g.x_axis for g in grasps]),
                                                  colors=[(220, 60, 60)], radii=0.001))
