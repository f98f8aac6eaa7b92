"""How `align` draws its targets in the recording."""
from __future__ import annotations

import numpy as np
import rerun as rr

from skills.context import SkillContext


def log_alignment(ctx: SkillContext, M: np.ndarray, direction: np.ndarray, targets: dict[str, np.ndarray]) -> None:
    """The assembly direction through M's origin and each gripper's target frame; the targets as an event."""
    origin = M[:3, 3]
    ctx.recorder.log("/world/plan/assembly_direction", rr.Arrows3D(origins=[origin - 0.1 * direction],
                                                                   vectors=[0.2 * direction], colors=[(255, 0, 255)],
                                                                   radii=0.003))
    for arm, X in targets.items():
        ctx.recorder.log(f"/world/plan/alignment_target/{arm}",
                         rr.Arrows3D(origins=[X[:3, 3]] * 3, vectors=(0.05 * X[:3, :3].T).tolist(),
                                     colors=[(255, 0, 0), (0, 255, 0), (0, 0, 255)], radii=0.002))
    ctx.log(f"align: targets {', '.join(f'{a} {np.round(X[:3, 3], 3).tolist()}' for a, X in targets.items())}")
