"""Where the pieces lie on the table, from the camera alone: each piece's imaginary-shape part registered
onto its observed cloud (perception/registration.py). The camera-based implementations (heuristic,
service) use it three times: `pick` checks grasps against the complete piece (the camera sees only its
top) and the hands' clearance once assembled; `align` carries it through the hand's motion since the
grasp (paper eq. 2) to seed the in-hand measurement. And where a piece is held (`register_held`): `align`'s
in-hand measurement, and `pick`'s of a piece it sets down or brings onto the piece on the table."""
from __future__ import annotations

import numpy as np

from perception.observation import Observation, PartCloud
from perception.registration import Model, Plausibility, register, register_near
from skills.context import SkillContext
from skills.geometry import pose_error
from skills.hand import between_pads

GRIP_TOLERANCE_M = 0.01
REGISTRATION_STARTS = 128  # rotations tried from scratch (many pieces look alike turned)
REGISTRATION_POINTS = 512  # the observed cloud is thinned to about this many points


def register_on_table(ctx: SkillContext, obs: Observation) -> dict[str, np.ndarray]:
    """part -> the pose of its model frame (the unbroken object's frame) in the world, for every observed
    part with an imaginary shape; registered once per plan and kept in `ctx.task.table_registration`."""
    cache, normals = ctx.task.table_registration, ctx.task.imaginary_normals
    camera = np.asarray(ctx.cfg.scene.cameras[0].position, dtype=float)
    for part, seen in obs.parts.items():
        if part in cache or part not in obs.imaginary:
            continue
        step = max(1, len(seen.points) // REGISTRATION_POINTS)
        lying = Plausibility(seen.points, ctx.cfg.scene.table.top_z, camera)
        cache[part], rms = register(seen.points[::step], Model(obs.imaginary[part], normals.get(part)),
                                    starts=REGISTRATION_STARTS, seed=ctx.cfg.seed,
                                    observed_normals=seen.normals[::step], plausibility=lying)
        ctx.log(f"registered {part!r} on the table (residual {rms * 1000:.1f} mm)")
    return {part: cache[part] for part in obs.parts if part in cache}


def register_held(ctx: SkillContext, arm: str, part: str, seen: PartCloud, guess: np.ndarray, max_rms: float
                  ) -> tuple[np.ndarray | None, str]:
    """(the pose of the model frame of the piece `arm` holds, in the world, None where the view does not fit;
    how well it fits): its imaginary-shape part registered onto the camera's view `seen` from `guess` (where
    the hand carried it), searched for around `guess` where the residual exceeds `max_rms` (the piece slipped
    in the hand) or the pose leaves the fingers on nothing (`in_grip`)."""
    model = Model(ctx.task.imaginary_points[part], ctx.task.imaginary_normals.get(part))
    X_WP, rms = register(seen.points, model, guess, observed_normals=seen.normals)
    held = rms <= max_rms and in_grip(ctx, arm, part, X_WP)
    if not held:
        X_WP, rms = register_near(seen.points, model, guess, observed_normals=seen.normals)
        held = rms <= max_rms and in_grip(ctx, arm, part, X_WP)
    if rms > max_rms:
        return None, f"registration residual {rms * 1000:.1f} mm > max_icp_rms_m {max_rms * 1000:.1f} mm"
    if not held:
        return None, (f"registered {pose_error(X_WP, guess)[0] * 1000:.0f} mm off the hand's carry, with nothing "
                      "between the closed fingers")
    return X_WP, f"residual {rms * 1000:.1f} mm"


def in_grip(ctx: SkillContext, arm: str, part: str, X_WP: np.ndarray) -> bool:
    """Whether the piece, its model frame at X_WP, has material where `arm`'s fingers close (between the pads,
    within `GRIP_TOLERANCE_M`): while they hold it, a pose that leaves them on nothing is a wrong fit (measured:
    a held piece registered 274 mm and 99 deg off the hand, set down from there)."""
    X_WG = ctx.tcp_pose(arm)
    points = ctx.task.imaginary_points[part] @ X_WP[:3, :3].T + X_WP[:3, 3]
    half = ctx.state(arm).gripper_width / 2 + GRIP_TOLERANCE_M
    return bool(between_pads((points - X_WG[:3, 3]) @ X_WG[:3, :3], half, GRIP_TOLERANCE_M).any())
