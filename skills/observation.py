"""What the camera says about the scene's pieces: one observation of the pieces only, with the imaginary
assembled shape attached, and how far a piece moved between two observations."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy.spatial import cKDTree

from hw.types import Frame
from perception.observation import Observation
from skills.context import SkillContext
from skills.geometry import sample_surface
from models.planner import PlanningError

IMAGINARY_POINTS = 2048


def imaginary_shape(asset, n: int = IMAGINARY_POINTS, seed: int = 0) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """The imaginary assembled shape S: each piece's surface points in the unbroken object's frame (the
    runtime knows the object it is asked to assemble; the camera does not), and their outward normals."""
    rng = np.random.default_rng(seed)
    points, normals = {}, {}
    for piece in asset.pieces:
        points[piece.name], normals[piece.name] = sample_surface(piece.mesh(), n, rng)
    return points, normals


def observe_parts(ctx: SkillContext, only: list[str] | None = None, frame: Frame | None = None) -> Observation:
    """One camera observation of the scene's pieces only (the label image also names robot links and the
    table; perception is asked about the pieces; `only`: just these, e.g. those still on the table while
    a hand holds the other out of view), with the imaginary shape attached (computed once, kept in
    `ctx.task`). `frame`: one already taken (default: a new one)."""
    asset = ctx.task.asset
    if asset is None:
        return ctx.observe()
    names = [p.name for p in asset.pieces if only is None or p.name in only]
    frame = ctx.camera_frame() if frame is None else frame
    frame = replace(frame, label_names={k: v for k, v in frame.label_names.items() if v in names})
    try:
        obs = ctx.observe(frame)
    except ValueError as exc:  # perception.clouds.PerceptionError: a piece not seen well enough
        raise PlanningError(str(exc)) from None
    missing = [n for n in names if n not in obs.parts]
    if missing:
        raise PlanningError(f"the camera does not see piece(s) {missing} (sees {sorted(obs.parts)})")
    task = ctx.task
    if not task.imaginary_points:
        task.imaginary_points, task.imaginary_normals = imaginary_shape(asset, seed=ctx.cfg.seed)
    return replace(obs, parts={n: obs.parts[n] for n in names}, imaginary=task.imaginary_points)


def displacement(before: Observation, after: Observation, part: str) -> float:
    """How far the piece's visible surface moved: the median distance of the points seen now to the
    surface seen before (robust to the gripper hiding part of it, unlike the centroid)."""
    dist, _ = cKDTree(before.parts[part].points).query(after.parts[part].points)
    return float(np.median(dist))
