"""The way to a grasp, shared by `pick` and its turn seam-down (skills/pick/turn.py): open the fingers as
wide as each grasp needs, go to the hover and the pre-grasp poses (backing off to the start pose when held
back on the way: a hand on a piece), then approach the grasp poses slowly."""
from __future__ import annotations

from collections.abc import Generator

import numpy as np

from perception.observation import Observation
from skills.context import SkillContext
from skills.hand import pregrasp_width
from skills.motion import blocked, move_grippers, move_until, move_until_blocked
from skills.pick.grasp_choice import Choice
from skills.pick.params import PickParams


def opening_widths(seen: Observation, chosen: Choice) -> dict[str, float]:
    """arm -> how far to open for its grasp (`pregrasp_width` of its piece's points as `seen`)."""
    return {arm: pregrasp_width((seen.parts[c[0].part].points - c[0].X_WG[:3, 3]) @ c[0].X_WG[:3, :3])
            for arm, c in chosen.items()}


def approach(ctx: SkillContext, p: PickParams, chosen: Choice, widths: dict[str, float],
             start: dict[str, np.ndarray]) -> Generator[None, None, str]:
    """Bring the arms of `chosen` to their grasp poses, fingers open to `widths`. Returns why they went back
    to `start` instead ("" once at the grasp poses, or held back just before them: they close there)."""
    arms = list(chosen)
    yield from move_grippers(ctx, {arm: (widths[arm], None) for arm in arms})
    for via, name in ((3, "hover"), (1, "pre-grasp")):
        why = yield from move_until(ctx, {arm: c[via] for arm, c in chosen.items()}, p.speed, [blocked(ctx, arms)])
        if why:
            yield from move_until_blocked(ctx, start, p.speed)
            return f"on the way to the {name} pose: {why}"
    if not (yield from move_until_blocked(ctx, {arm: c[2] for arm, c in chosen.items()}, p.approach_speed)):
        ctx.log("pick: the approach was blocked before the grasp pose; closing there", "WARN")
    return ""
