"""The paper's data-collection heuristics (PAPER.md "Data-collection heuristics") at real scale.

Grasp: a random visible point of the part, an approach axis tilted min(30, |N(0, 25)|) (+-3) deg from the
inward normal in a random direction, never approaching from below; a random gripper x-axis orthogonal
to it, turned in 60 deg steps. At real scale the pieces are thin shells and a grasp must straddle
material (a rim, an edge, a handle) with the fingers: each sampled point's six x-axis turns are checked
against the camera's cloud (`finger_fit`: material between the pads narrower than the opening, nothing
where the open fingers or the palm come down) and the best-fitting turn is kept; each candidate (a retry)
is a NEW point. When no sampled point fits, the grasps that fit but would let the piece pivot are the
candidates, followed by the paper's six turns at one point where they are fewer than `n_candidates`. When
the observation says where each part lies (`poses`, registered by the runtime), the fingers are checked
against the complete part, its unseen underside included. Alignment: the assembled object
(the imaginary shape, else the observed parts) lifted above the parts and turned about horizontal axes
until its separation direction lies along the world y axis, the line between the two robots.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cache
from typing import Callable, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field
from scipy.spatial import cKDTree

from hw.panda.limits import GRIPPER_WIDTH_MAX
from models.plan import AssemblyPlan, GraspPose
from models.planner import PlanningError, Policy
from perception.observation import Observation, PartCloud
from skills.geometry import cross, rotation_about, rotation_between, unit
from skills.hand import (FINGER_LEN, FINGER_THICK, HAND_CLEARANCE_M, PAD_HALF_X, PAD_HALF_Z, PALM_DEPTH, PALM_HALF_X,
                         PALM_HALF_Y, PointSets, assembly_sweep, clear_once_assembled, contacts_hold_without_pivot,
                         on_own_side, pad_contacts, pregrasp_widths)

# The Panda hand in its TCP frame (z the approach, y the finger line), as `pick` opens it.
MAX_SPAN_M = 0.068  # the widest material between the pads: 80 mm opening less the margins
SPAN_SLACK_M = 0.006  # the pads look at material this far beyond half the widest span
COLUMN_MARGIN_M = 0.003  # the column the open fingers sweep, grown by this
MIN_PAD_POINTS = 3
FLOOR_CLEARANCE_M = 0.004  # fingertips at least this far above the part's lowest observed point
MIN_CANDIDATE_SPACING_M = 0.01
OBSTACLE_SAMPLE_STEP = 16  # the obstacle check's first pass looks at every 16th point
# The finger checks' regions, in cylinder coordinates about the approach line through the TCP (along it:
# TCP z; across: the distance from it), each grown by NEAR_SLACK_M, far more than the rounding between
# those coordinates and a grasp frame's: what they may see, so they look at those points only.
NEAR_SLACK_M = 1e-6
PADS_ACROSS_M = float(np.hypot(PAD_HALF_X, MAX_SPAN_M / 2 + SPAN_SLACK_M))
COLUMN_ACROSS_M = float(np.hypot(PAD_HALF_X + COLUMN_MARGIN_M, GRIPPER_WIDTH_MAX / 2 + FINGER_THICK))
PALM_ACROSS_M = float(np.hypot(PALM_HALF_X, PALM_HALF_Y))
_TIP_SIGNS = np.array([(sx, sy) for sx in (-1, 1) for sy in (-1, 1)], dtype=float)  # the fingertips' corners


def finger_fit(X_WG: np.ndarray, part: np.ndarray, obstacles: np.ndarray, floor_z: float) -> float | None:
    """How well a grasp at TCP pose X_WG straddles observed material (higher: narrower and better centred,
    a wall pinched across rather than a curved rim along its chord), or None if
    it cannot: fewer than 3 of the part's points between the pads, a span wider than `MAX_SPAN_M`, or
    material under the pads along one line only (skills/hand.py: the piece would pivot about it); an
    obstacle point in the column the open fingers sweep on the way in, or under the palm; fingertips
    below the part's lowest point (the table)."""
    return finger_fits(X_WG[None, None], part, lambda: obstacles, floor_z)[0]


def finger_fits(X_WG: np.ndarray, part: np.ndarray, obstacles: Callable[[], np.ndarray],
                floor_z: float, steady: bool = True) -> list[float | None]:
    """`finger_fit` of K turns at D TCP positions at once: grasps X_WG (D, K, 4, 4), those of one turn
    with one rotation; scores in the order of X_WG.reshape(-1, 4, 4). `part` and `obstacles()` may hold
    only the points the checks can see (each check is point by point, in each grasp's frame);
    `obstacles` is asked only if some grasp's pads fit. `steady=False` leaves out the pivot check."""
    depths, turns = X_WG.shape[:2]
    rotations, positions = X_WG[0, :, :3, :3], X_WG[:, 0, :3, 3]
    offsets = np.stack([part - t for t in positions]).reshape(-1, 3)  # as (part - t) for each TCP position
    own, grasp = [], []  # the points each grasp may have between its pads, in its frame; grasp k * D + d
    for turn, (depth, point) in enumerate(_maybe_at_pads(rotations, positions, part)):
        own.append(np.take(offsets, depth * len(part) + point, axis=0) @ rotations[turn])
        grasp.append(turn * depths + depth)
    own, grasp = np.concatenate(own), np.concatenate(grasp)
    pads = (np.abs(own[:, 0]) <= PAD_HALF_X) & (np.abs(own[:, 2]) <= PAD_HALF_Z) & \
        (np.abs(own[:, 1]) < MAX_SPAN_M / 2 + SPAN_SLACK_M)
    at_pads = PointSets(own, grasp, turns * depths) if pads.all() else PointSets(own[pads], grasp[pads], turns * depths)
    lo, hi = -at_pads.max(-at_pads.points[:, 1]), at_pads.max(at_pads.points[:, 1])
    fits = (at_pads.sizes >= MIN_PAD_POINTS) & ~(hi - lo > MAX_SPAN_M)
    if steady:
        fits &= contacts_hold_without_pivot(pad_contacts(at_pads))
    scores: list[float | None] = [None] * (turns * depths)
    if not fits.any():
        return scores
    fitting = np.flatnonzero(fits)
    open_half = pregrasp_widths(at_pads)[fitting] / 2
    X_fit = X_WG.swapaxes(0, 1).reshape(-1, 4, 4)[fitting]
    for k in fitting[_fingers_come_down_clear(X_fit, open_half, obstacles(), floor_z)]:
        turn, depth = divmod(int(k), depths)
        scores[depth * turns + turn] = -(hi[k] - lo[k] + abs(hi[k] + lo[k]) / 2) / MAX_SPAN_M  # a narrow pinch, centred
    return scores


def _maybe_at_pads(rotations: np.ndarray, positions: np.ndarray, part: np.ndarray
                   ) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per turn, (depth, point) index pairs, ascending: the points in the pad area of the grasp at that
    depth and perhaps a few more (grasps: turns `rotations` (K, 3, 3) about one approach axis at TCP
    `positions` (D, 3) along it; their coordinates worked out with other roundings, the area grown by
    NEAR_SLACK_M)."""
    axes = rotations.transpose(0, 2, 1).reshape(-1, 3)  # (3K, 3): each turn's x, y, z axes
    coords = (axes @ part.T).reshape(len(rotations), 3, len(part))  # (K, 3, N), less the TCP's
    tcp = (axes @ positions.T).reshape(len(rotations), 3, len(positions))  # (K, 3, D)
    across = np.ones((len(rotations), len(part)), dtype=bool)  # (K, N): x and y within the pads, any depth
    for axis, half in ((0, PAD_HALF_X), (1, MAX_SPAN_M / 2 + SPAN_SLACK_M)):
        low = tcp[:, axis].min(axis=1, keepdims=True) - half - NEAR_SLACK_M
        high = tcp[:, axis].max(axis=1, keepdims=True) + half + NEAR_SLACK_M
        across &= (coords[:, axis] >= low) & (coords[:, axis] <= high)
    along = np.abs(coords[0, 2] - tcp[0, 2][:, None]) <= PAD_HALF_Z + NEAR_SLACK_M  # (D, N): z, each depth
    out = []
    for turn_across in across:
        points = np.flatnonzero(turn_across)
        depth, which = np.nonzero(along[:, points])
        out.append((depth, points[which]))
    return out


def _fingers_come_down_clear(X_WG: np.ndarray, open_half: np.ndarray, obstacles: np.ndarray,
                             floor_z: float) -> np.ndarray:
    """(K,) bool per grasp (K, 4, 4) opened `open_half` (K,) wide each side: its fingertips above the floor,
    no obstacle point in the column its open fingers sweep on the way in or under its palm. A sparse
    sample of the obstacles first: most grasps that hit them hit it there too."""
    clear = _tips_above(X_WG, open_half, floor_z)
    for sample in (obstacles[::OBSTACLE_SAMPLE_STEP], obstacles):
        still = np.flatnonzero(clear)
        clear[still] = ~_hits(X_WG[still], open_half[still], sample)
    return clear


def _tips_above(X_WG: np.ndarray, open_half: np.ndarray, floor_z: float) -> np.ndarray:
    """(K,) bool: the open fingertips of each grasp at least FLOOR_CLEARANCE_M above `floor_z`."""
    R, t = X_WG[:, :3, :3], X_WG[:, :3, 3]
    tips = np.empty((len(X_WG), len(_TIP_SIGNS), 3))
    tips[..., 0] = _TIP_SIGNS[:, 0] * PAD_HALF_X
    tips[..., 1] = _TIP_SIGNS[:, 1] * (open_half[:, None] + FINGER_THICK)
    tips[..., 2] = PAD_HALF_Z
    tips_z = (np.matmul(tips, R.transpose(0, 2, 1)) + t[:, None])[..., 2]
    return ~(tips_z.min(axis=1) < floor_z + FLOOR_CLEARANCE_M)


def _hits(X_WG: np.ndarray, open_half: np.ndarray, obstacles: np.ndarray) -> np.ndarray:
    """(K,) bool: an obstacle point in the column each grasp's open fingers sweep, or under its palm."""
    p = np.matmul(obstacles - X_WG[:, None, :3, 3], X_WG[:, :3, :3])
    x, y, z = np.abs(p[..., 0]), np.abs(p[..., 1]), p[..., 2]
    half = open_half[:, None]
    column = (x <= PAD_HALF_X + COLUMN_MARGIN_M) & (z <= PAD_HALF_Z) & (y >= half - COLUMN_MARGIN_M) & \
        (y <= half + FINGER_THICK)
    palm = (z < -FINGER_LEN) & (z >= -FINGER_LEN - PALM_DEPTH) & (x <= PALM_HALF_X) & (y <= PALM_HALF_Y)
    return np.any(column | palm, axis=1)


class _ApproachLine:
    """Points in cylinder coordinates about the line through a sampled contact along its approach axis:
    along it, and the square of the distance from it (from the points' squared norms, worked out once)."""

    def __init__(self, points: np.ndarray, squared_norms: np.ndarray, contact: np.ndarray,
                 approach: np.ndarray) -> None:
        projected = points @ np.column_stack([approach, contact])
        self.points = points
        self.along = projected[:, 0] - contact @ approach
        self.across_sq = squared_norms - 2 * projected[:, 1] + contact @ contact - self.along ** 2

    def near(self, depths_m: list[float], regions: tuple[tuple[float, float, float], ...]) -> np.ndarray:
        """The points in any of the `regions` about a TCP at any of `depths_m` along the line: (from, to
        along the approach relative to the TCP, the largest distance from the line), grown by NEAR_SLACK_M."""
        inside = np.zeros(len(self.points), dtype=bool)
        for z_from, z_to, across in regions:
            inside |= (self.along >= np.min(depths_m) + z_from - NEAR_SLACK_M) & \
                (self.along <= np.max(depths_m) + z_to + NEAR_SLACK_M) & (self.across_sq <= (across + NEAR_SLACK_M) ** 2)
        return self.points[inside]


PAD_REGION = ((-PAD_HALF_Z, PAD_HALF_Z, PADS_ACROSS_M),)
OBSTACLE_REGIONS = ((-np.inf, PAD_HALF_Z, COLUMN_ACROSS_M), (-FINGER_LEN - PALM_DEPTH, -FINGER_LEN, PALM_ACROSS_M))


class _FingerChecks:
    """`finger_fits` for one part's grasp search: its material, the obstacles and the floor, of which each
    sampled contact's grasps look only at the points near its approach line (the column the open fingers
    sweep has no end behind the hand: the obstacles are looked at only when some grasp's pads fit)."""

    def __init__(self, material: np.ndarray, obstacles: np.ndarray, floor_z: float) -> None:
        self._material, self._obstacles, self._floor_z = material, obstacles, floor_z
        self._material_sq, self._obstacles_sq = (np.einsum("ij,ij->i", p, p) for p in (material, obstacles))

    def scores(self, X_WG: np.ndarray, contact: np.ndarray, approach: np.ndarray,
               depths_m: list[float], steady: bool = True) -> list[float | None]:
        """`finger_fits` of grasps (D, K, 4, 4) approaching `contact` along `approach`, their TCPs
        `depths_m` (D,) past it."""
        material = _ApproachLine(self._material, self._material_sq, contact, approach)
        return finger_fits(X_WG, material.near(depths_m, PAD_REGION), lambda: _ApproachLine(
            self._obstacles, self._obstacles_sq, contact, approach).near(depths_m, OBSTACLE_REGIONS), self._floor_z,
            steady)


def _shallowest_fits(poses: np.ndarray, scores: list[float | None]) -> list[tuple[float, np.ndarray]]:
    """(score, TCP pose) of the fitting turns at the shallowest depth where any fits (poses (D, K, 4, 4)
    and their `finger_fits` scores, depth-major); empty if none fits at any depth."""
    turns = poses.shape[1]
    for d, at_depth in enumerate(poses):
        fits = [(score, X_WG) for X_WG, score in zip(at_depth, scores[d * turns:(d + 1) * turns]) if score is not None]
        if fits:
            return fits
    return []


def seam_normal(first: np.ndarray, second: np.ndarray, towards: np.ndarray, within_m: float) -> np.ndarray:
    """The unit normal, on `towards`' side, of the plane fitted (least squares) to where two parts meet:
    the points of each within `within_m` of the other. `towards` itself where fewer than 10 such points."""
    near = [a[cKDTree(b).query(a, distance_upper_bound=within_m)[0] < within_m] for a, b in ((first, second),
                                                                                      (second, first))]
    seam = np.concatenate(near)
    if len(seam) < 10:
        return towards
    normal = np.linalg.svd(seam - seam.mean(axis=0), full_matrices=False)[2][-1]
    return unit(normal if normal @ towards >= 0 else -normal)


class HeuristicParams(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    approach_sigma_deg: float = Field(25.0, ge=0, description="sigma of the tilt from the inward normal")
    approach_max_deg: float = Field(30.0, ge=0, le=90, description="the tilt is capped here")
    approach_jitter_deg: float = Field(3.0, ge=0, le=10)
    max_approach_up: float = Field(0.0, ge=-1, le=1, description="largest allowed z of the approach axis "
                                   "(0: horizontal at most, never from below)")
    grasp_depth_m: float = Field(0.01, ge=0, le=0.05, description="TCP this far past the contact point")
    deeper_m: tuple[float, ...] = Field((0.006, 0.012), description="finger-fit tries these extra depths when "
                                        "the pads find too little material at grasp_depth_m")
    min_clearance_m: float = Field(0.01, ge=0, description="grasp points at least this high above the part's "
                                   "lowest observed point (the fingers must not hit the table)")
    n_candidates: int = Field(12, ge=1, le=36, description="grasp candidates per arm: fitting points (one per "
                              "retry, unreachable ones skipped), else the turns at one point")
    candidate_step_deg: float = Field(60.0, gt=0, le=180)
    tries: int = Field(100, ge=1, le=10000, description="samples per grasp and per alignment rotation")
    fit_fingers: bool = Field(True, description="keep only grasps whose fingers straddle observed material")
    fit_tries: int = Field(400, ge=1, le=10000, description="points sampled while collecting fitting grasps")
    lift_m: float = Field(0.3, ge=0, le=1.0, description="alignment pose height above the parts' midpoint")
    max_tilt_deg: float = Field(45.0, ge=0, le=90, description="random turn about each horizontal axis")
    min_abs_y: float = Field(0.8, ge=0, le=1, description="required |y| of the turned separation direction")
    direction: Literal["centroids", "seam"] = Field(
        "centroids", description="the disassembly direction from the imaginary shape: the line between the parts' "
        "centroids (the paper's), or the normal of the plane fitted to the seam (the points of each part within "
        "seam_m of the other)")
    seam_m: float = Field(0.008, gt=0, le=0.05)


@dataclass(frozen=True)
class Registered:
    """A part as registration placed it: its complete points (world), its centre (of the surface points:
    about the centre of mass of a thin shell), whether a grasp (TCP pose) keeps the hand clear of the
    other piece once assembled, and whether it keeps the whole hand on the part's side of the seam there
    (so that it cannot meet the other piece's hand, wherever that one holds)."""

    points: np.ndarray
    centre: np.ndarray
    clears: Callable[[np.ndarray], bool]
    own_side: Callable[[np.ndarray], bool]


def _lever(X_WG: np.ndarray, centre: np.ndarray) -> float:
    """Distance (m) from `centre` to the grasp's finger line (through the TCP along its y axis)."""
    offset = centre - X_WG[:3, 3]
    return float(np.linalg.norm(offset - (offset @ X_WG[:3, 1]) * X_WG[:3, 1]))


def _random_perpendicular(v: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    while True:
        r = rng.normal(size=3)
        r -= r.dot(v) * v
        if np.linalg.norm(r) > 1e-6:
            return unit(r)


def _pose(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, :3], pose[:3, 3] = rotation, translation
    return pose


@cache
def _turn_sines_cosines(count: int, step_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """(count,) each: sin and cos of the turns' angles, k * `step_deg`."""
    angles = [np.radians(k * step_deg) for k in range(count)]
    return np.array([np.sin(a) for a in angles]), np.array([np.cos(a) for a in angles])


def _turn_rotations(approach: np.ndarray, x_axis: np.ndarray, count: int, step_deg: float) -> np.ndarray:
    """(count, 3, 3) grasp rotations (columns x, y, z = the approach), the x-axis turned about the
    approach in `step_deg` steps: skills.geometry.rotation_about's Rodrigues formula, all turns at once."""
    sin, cos = _turn_sines_cosines(count, step_deg)
    k = np.array([[0, -approach[2], approach[1]], [approach[2], 0, -approach[0]], [-approach[1], approach[0], 0]])
    turns = np.eye(3) + sin[:, None, None] * k + np.matmul((1 - cos)[:, None, None] * k, k)
    x_k = np.matmul(turns, x_axis)
    return np.stack([x_k, cross(approach, x_k), np.broadcast_to(approach, x_k.shape)], axis=-1)


class HeuristicPolicy(Policy):
    name = "heuristic"
    Params = HeuristicParams

    def __init__(self, params: HeuristicParams | None = None) -> None:
        self.params = params or HeuristicParams()

    # -- grasps --------------------------------------------------------------------------------------
    def graspable(self, cloud: PartCloud) -> np.ndarray:
        """(N,) bool: points high enough off the table whose approach cone reaches a non-upward axis."""
        p = self.params
        high_enough = cloud.points[:, 2] >= cloud.points[:, 2].min() + p.min_clearance_m
        reach = np.sin(np.radians(p.approach_max_deg + p.approach_jitter_deg))
        return high_enough & (-cloud.normals[:, 2] <= p.max_approach_up + reach)

    def _approach(self, inward: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        p = self.params
        tilt = min(p.approach_max_deg, abs(rng.normal(0.0, p.approach_sigma_deg)))
        tilt = max(0.0, tilt + rng.uniform(-p.approach_jitter_deg, p.approach_jitter_deg))
        side = _random_perpendicular(inward, rng)
        return unit(np.cos(np.radians(tilt)) * inward + np.sin(np.radians(tilt)) * side)

    def _sample_approach(self, part: str, cloud: PartCloud, eligible: np.ndarray,
                         rng: np.random.Generator) -> tuple[int, np.ndarray]:
        """A random eligible point and a paper-distributed approach axis that does not point up."""
        p = self.params
        for _ in range(p.tries):
            index = int(rng.choice(eligible))
            approach = self._approach(-unit(cloud.normals[index]), rng)
            if approach[2] <= p.max_approach_up:
                return index, approach
        raise PlanningError(f"part {part!r}: {p.tries} sampled approach axes all pointed up from below")

    def _turns(self, part: str, contact: np.ndarray, approach: np.ndarray, x_axis: np.ndarray,
               count: int) -> list[GraspPose]:
        """`count` turns of the x-axis about the approach, `candidate_step_deg` apart."""
        poses = self._turn_poses(_turn_rotations(approach, x_axis, count, self.params.candidate_step_deg),
                                 contact, approach, [self.params.grasp_depth_m])
        return [GraspPose(part=part, X_WG=X_WG.copy(), contact_point=contact) for X_WG in poses[0]]

    @staticmethod
    def _turn_poses(rotations: np.ndarray, contact: np.ndarray, approach: np.ndarray,
                    depths_m: list[float]) -> np.ndarray:
        """(D, K, 4, 4) TCP poses of the turns (rotations (K, 3, 3), `_turn_rotations`), each TCP at one of
        the depths past `contact`."""
        poses = np.zeros((len(depths_m), len(rotations), 4, 4))
        poses[..., :3, :3] = rotations
        poses[..., :3, 3] = (contact + np.array(depths_m)[:, None] * approach)[:, None]
        poses[..., 3, 3] = 1.0
        return poses

    def grasp_candidates(self, part: str, cloud: PartCloud, rng: np.random.Generator,
                         obstacles: np.ndarray | None = None, registered: Registered | None = None) -> list[GraspPose]:
        """`n_candidates` grasps of `part`, one per sampled point, each at the x-axis turn (60 deg steps)
        whose fingers best straddle the material (the observed cloud, and the `registered` part's
        complete points); `obstacles`: every point the hand must not land on (both parts), default the
        material. A registered part's candidates come in two groups, those whose hand stays clear of the
        other piece once assembled first (sampling goes on until `n_candidates` of them, or `fit_tries`),
        each ordered by its lever: the distance from the part's centre to the line the fingers close
        along, about which gravity and the carry's accelerations turn a friction grasp."""
        p = self.params
        eligible = np.flatnonzero(self.graspable(cloud))
        if len(eligible) == 0:
            raise PlanningError(f"part {part!r}: no observed point can be grasped without approaching from below")
        index, approach = self._sample_approach(part, cloud, eligible, rng)
        first = self._turns(part, np.asarray(cloud.points[index], dtype=np.float64), approach,
                            _random_perpendicular(approach, rng),
                            min(p.n_candidates, round(360.0 / p.candidate_step_deg)))
        if not p.fit_fingers:
            return first
        material = cloud.points if registered is None else np.concatenate([cloud.points, registered.points])
        obstacles = material if obstacles is None else obstacles
        floor = float(cloud.points[:, 2].min())  # the part lies on the table: its lowest observed point
        checks = _FingerChecks(material, obstacles, floor)
        # Grasps that hold without pivoting; where no sampled point has one, those that only pivot (a piece
        # that swings in the hand still comes along; fingers that land on material close on nothing), and
        # after too few of those the unchecked turns, so that a retry has something left to try.
        steady = self._fitting(part, cloud, eligible, rng, checks, registered, steady=True)
        if steady:
            return steady[:p.n_candidates]
        pivoting = self._fitting(part, cloud, eligible, rng, checks, registered, steady=False)[:p.n_candidates]
        return pivoting + first[:p.n_candidates - len(pivoting)]

    def _fitting(self, part: str, cloud: PartCloud, eligible: np.ndarray, rng: np.random.Generator,
                 checks: _FingerChecks, registered: Registered | None, steady: bool) -> list[GraspPose]:
        """Up to `n_candidates` new points' best-fitting grasps, sampled over `fit_tries` points (see
        `grasp_candidates`); `steady`: as for `finger_fits`."""
        p = self.params
        step, depths = self._turns_and_depths()
        fitting: list[GraspPose] = []
        clear: list[bool] = []  # per fitting candidate: its hand clears the other piece once assembled
        separate: list[bool] = []  # ... and stays on its part's side of the seam
        for _ in range(p.fit_tries):
            if sum(clear) == p.n_candidates:
                break
            index, approach = self._sample_approach(part, cloud, eligible, rng)
            contact = np.asarray(cloud.points[index], dtype=np.float64)
            rotations = _turn_rotations(approach, _random_perpendicular(approach, rng), step, p.candidate_step_deg)
            poses = self._turn_poses(rotations, contact, approach, depths)
            scores = checks.scores(poses, contact, approach, depths, steady)
            turns = [GraspPose(part=part, X_WG=X_WG.copy(), contact_point=contact, score=score)
                     for score, X_WG in _shallowest_fits(poses, scores)]
            if not turns or any(np.linalg.norm(contact - g.contact_point) <= MIN_CANDIDATE_SPACING_M for g in fitting):
                continue
            clearing = [g for g in turns if registered is None or registered.clears(g.X_WG)]
            apart = [g for g in clearing if registered.own_side(g.X_WG)] if registered is not None else []
            fitting.append(max(apart or clearing or turns, key=lambda g: g.score))
            clear.append(bool(clearing))
            separate.append(bool(apart))
        if registered is not None:  # those that clear the other piece first (hands apart first), each by lever
            order = sorted(range(len(fitting)), key=lambda i: (not clear[i], not separate[i],
                                                               _lever(fitting[i].X_WG, registered.centre)))
            fitting = [fitting[i] for i in order]
        return fitting

    def fit_to_hand(self, obs: Observation, plan: AssemblyPlan, part: str, proposed: list[GraspPose],
                    rng: np.random.Generator, radius_m: float = 0.05, nearby_tries: int = 60) -> list[GraspPose]:
        """Another planner's grasps of `part` (a point, an approach axis and an x-axis each, as the
        learned actor proposes them) made to straddle material as this policy's own do: the proposal's
        x-axis turned about its approach in `candidate_step_deg` steps, the TCP `grasp_depth_m` past the
        point (then `deeper_m` further), checked against the cloud and the registered part as
        `grasp_candidates` checks its own, the best-fitting turn kept (one that clears the other piece
        once assembled first). Where no turn fits, up to `nearby_tries` of this policy's own samples at
        graspable points within `radius_m` of the proposed one. Those whose pads hold without pivoting
        come first, then those that pivot, then the proposals nothing fits, unchanged: each group in the
        proposer's order (the proposer's score stays with each grasp)."""
        names = tuple(g.part for g in plan.grasps.values())
        registered = self._registered(obs, names, plan.disassembly_dir, plan.alignment) if len(names) == 2 else {}
        here = registered.get(part)
        cloud = obs.parts[part]
        material = cloud.points if here is None else np.concatenate([cloud.points, here.points])
        everything = np.concatenate([obs.parts[n].points for n in obs.parts] + [r.points for r in registered.values()])
        checks = _FingerChecks(material, everything, float(cloud.points[:, 2].min()))
        graspable = self.graspable(cloud)
        groups: tuple[list[GraspPose], list[GraspPose], list[GraspPose]] = ([], [], [])
        for grasp in proposed:
            contact = np.asarray(grasp.contact_point, dtype=np.float64)
            tries = [(contact, unit(grasp.approach), grasp.x_axis)]
            near = np.flatnonzero(graspable & (np.linalg.norm(cloud.points - contact, axis=1) <= radius_m))
            for _ in range(nearby_tries if len(near) else 0):
                index, approach = self._sample_approach(part, cloud, near, rng)
                tries.append((np.asarray(cloud.points[index], dtype=np.float64), approach,
                              _random_perpendicular(approach, rng)))
            fitted = self._first_fit(checks, here, tries)
            if fitted is None:
                groups[2].append(grasp)
            else:
                group, X_WG, point = fitted
                groups[group].append(replace(grasp, X_WG=X_WG, contact_point=point))
        return [g for group in groups for g in group]

    def _first_fit(self, checks: _FingerChecks, here: Registered | None,
                   tries: list[tuple[np.ndarray, np.ndarray, np.ndarray]]) -> tuple[int, np.ndarray, np.ndarray] | None:
        """(0 if steady else 1, TCP pose, contact) of the first try (contact, approach, x-axis) at which a
        turn fits without pivoting, else of the first at which one fits pivoting; approaches from below
        are skipped."""
        p = self.params
        step, depths = self._turns_and_depths()
        pivoting = None
        for contact, approach, x_axis in tries:
            if approach[2] > p.max_approach_up:
                continue
            poses = self._turn_poses(_turn_rotations(approach, x_axis, step, p.candidate_step_deg), contact,
                                     approach, depths)
            if (steady := self._best_turn(checks, here, poses, contact, approach, depths, True)) is not None:
                return 0, steady, contact
            if pivoting is None and (pivot := self._best_turn(checks, here, poses, contact, approach, depths,
                                                              False)) is not None:
                pivoting = (1, pivot, contact)
        return pivoting

    @staticmethod
    def _best_turn(checks: _FingerChecks, here: Registered | None, poses: np.ndarray, contact: np.ndarray,
                   approach: np.ndarray, depths: list[float], steady: bool) -> np.ndarray | None:
        """The best-fitting of the turns `poses` at the shallowest depth where any fits (one that clears the
        other piece once assembled first), or None."""
        turns = _shallowest_fits(poses, checks.scores(poses, contact, approach, depths, steady))
        if not turns:
            return None
        clearing = [t for t in turns if here is None or here.clears(t[1])]
        return max(clearing or turns, key=lambda t: t[0])[1].copy()

    def _turns_and_depths(self) -> tuple[int, list[float]]:
        """How many x-axis turns a grasp point gets, and the TCP depths past it tried (the deeper ones where
        none fits)."""
        p = self.params
        return max(1, round(360.0 / p.candidate_step_deg)), [p.grasp_depth_m + extra for extra in (0.0, *p.deeper_m)]

    # -- alignment -----------------------------------------------------------------------------------
    def alignment(self, obs: Observation, names: tuple[str, str], rng: np.random.Generator
                  ) -> tuple[np.ndarray, np.ndarray]:
        """(disassembly direction in the world at the alignment pose, M: the imaginary frame — or the
        world when there is no imaginary shape — to the alignment pose)."""
        p = self.params
        observed = [obs.parts[n].points.mean(axis=0) for n in names]
        towards_second = 1.0 if observed[1][1] >= observed[0][1] else -1.0  # part 2 ends on arm 2's side
        if all(n in obs.imaginary for n in names):
            shapes = [np.asarray(obs.imaginary[n], dtype=np.float64) for n in names]
            centres = [s.mean(axis=0) for s in shapes]
            centre = np.concatenate(shapes).mean(axis=0)
        else:
            centres, centre = observed, (observed[0] + observed[1]) / 2
        separation = centres[1] - centres[0]
        if np.linalg.norm(separation) < 1e-6:
            raise PlanningError(f"parts {names[0]!r} and {names[1]!r} have the same centroid: no separation direction")
        separation = unit(separation)
        if p.direction == "seam" and all(n in obs.imaginary for n in names):
            separation = seam_normal(shapes[0], shapes[1], separation, p.seam_m)
        target = (observed[0] + observed[1]) / 2 + np.array([0.0, 0.0, p.lift_m])
        yaw = np.eye(3)
        if np.linalg.norm(separation[:2]) > 1e-6:  # turn about z first so the tilts have a chance
            horizontal = np.array([separation[0], separation[1], 0.0])
            yaw = rotation_between(unit(horizontal), np.array([0.0, towards_second, 0.0]))
        limit = np.radians(p.max_tilt_deg)
        for _ in range(p.tries):
            tilt = (rotation_about(np.array([1.0, 0, 0]), rng.uniform(-limit, limit))
                    @ rotation_about(np.array([0, 1.0, 0]), rng.uniform(-limit, limit)))
            rotation = tilt @ yaw
            if (rotation @ separation)[1] * towards_second > p.min_abs_y:
                break
        else:  # e.g. a vertical seam: tilts of 45 deg cannot reach |y| > 0.8; take the direct turn
            rotation = rotation_between(separation, np.array([0.0, towards_second, 0.0]))
        alignment = _pose(rotation, target) @ _pose(np.eye(3), -centre)
        return unit(rotation @ separation), alignment

    @staticmethod
    def _registered(obs: Observation, names: tuple[str, str], direction: np.ndarray, alignment: np.ndarray,
                    ) -> dict[str, Registered]:
        """What registration (`obs.poses`) tells about each part: its complete points in the world, its
        centre, and whether a hand there clears the other piece over the assembly (skills/hand.py, in
        the imaginary frame: piece 2 comes in along -d, piece 1 along +d). Empty when not registered."""
        if not all(n in obs.poses and n in obs.imaginary for n in names):
            return {}
        d = alignment[:3, :3].T @ direction  # in the imaginary frame
        along = {n: np.asarray(obs.imaginary[n], dtype=np.float64) @ unit(d) for n in names}
        out = {}
        for k, (part, other) in enumerate((names, names[::-1])):
            X = obs.poses[part]
            shape = np.asarray(obs.imaginary[part], dtype=np.float64)
            other_shape = np.asarray(obs.imaginary[other], dtype=np.float64)
            sweep = assembly_sweep(d, 1.0 if k == 1 else -1.0)
            points = shape @ X[:3, :3].T + X[:3, 3]
            # The seam's plane across d: halfway between the facing ends of the two parts' extents along it.
            side = 1.0 if along[part].mean() >= along[other].mean() else -1.0
            seam = (np.percentile(side * along[part], 5) + np.percentile(side * along[other], 95)) / 2

            X_inv = np.linalg.inv(X)  # world -> the imaginary frame, where the hand ends once assembled

            def clears(X_WG: np.ndarray, X_inv=X_inv, other_shape=other_shape, sweep=sweep) -> bool:
                return clear_once_assembled(X_inv @ X_WG, [other_shape], [], sweep, HAND_CLEARANCE_M)

            def own_side(X_WG: np.ndarray, X_inv=X_inv, normal=side * unit(d), seam=seam) -> bool:
                return on_own_side(X_inv @ X_WG, normal, seam, HAND_CLEARANCE_M / 2)
            out[part] = Registered(points=points, centre=points.mean(axis=0), clears=clears, own_side=own_side)
        return out

    # -- the plan ------------------------------------------------------------------------------------
    def regrasp(self, obs: Observation, plan: AssemblyPlan, arm: str, part: str,
                rng: np.random.Generator) -> list[GraspPose]:
        """Candidates on `part`'s cloud as seen now, registered where `obs.poses` places both parts."""
        names = tuple(plan.grasps[a].part for a in plan.grasps)
        registered = self._registered(obs, names, plan.disassembly_dir, plan.alignment) if len(names) == 2 else {}
        here = registered.get(part)
        obstacles = obs.parts[part].points if here is None else np.concatenate([obs.parts[part].points, here.points])
        return self.grasp_candidates(part, obs.parts[part], rng, obstacles, here)

    def plan(self, obs: Observation, arms: tuple[str, str], rng: np.random.Generator) -> AssemblyPlan:
        if len(obs.parts) < 2:
            raise PlanningError(f"need two observed parts, got {sorted(obs.parts)}")
        names = (list(obs.parts)[0], list(obs.parts)[1])
        direction, alignment = self.alignment(obs, names, rng)
        registered = self._registered(obs, names, direction, alignment)
        everything = np.concatenate([obs.parts[n].points for n in names] + [r.points for r in registered.values()])
        candidates = {arm: self.grasp_candidates(name, obs.parts[name], rng, everything, registered.get(name))
                      for arm, name in zip(arms, names)}
        return AssemblyPlan(
            grasps={arm: options[0] for arm, options in candidates.items()},
            disassembly_dir=direction, alignment=alignment,
            affordance={name: self.graspable(obs.parts[name]).astype(np.float64) for name in names},
            candidates=candidates, source=self.name)
