"""Ground truth for learning: feasible disassembly directions of a piece pair, and the paper's
alignment poses.

Feasible directions: the moving piece is slid along a unit direction d in steps of `step` metres
(the assembled pose is the start) and checked for collision against the fixed piece(s) with FCL on
the convex collision parts. The convex parts of two mating fragments already overlap a little in the
assembled pose (coacd hulls bridge small concavities of the rough seam), so a direction is blocked
when some pair of convex parts penetrates deeper than it did in the assembled pose plus
`tolerance`; it is free once the two are separated along d (the moving piece's lowest extent along d
beyond the fixed piece's highest), or after `distance` metres when one is given.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import fcl
import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from objects.asset import AssetRecord, PieceAsset
from objects.errors import ObjectError


@dataclass(frozen=True)
class DisassemblyGT:
    directions: np.ndarray  # (K, 3) unit, object frame: the moving piece slides along +d
    feasible: np.ndarray  # (K,) bool
    fraction: float  # feasible.mean()
    moving: int
    fixed: tuple[int, ...]

    @property
    def feasible_directions(self) -> np.ndarray:
        return self.directions[self.feasible]

    def central_direction(self) -> np.ndarray:
        """The feasible direction closest to the mean of the feasible ones (the middle of the free cone)."""
        free = self.feasible_directions
        if len(free) == 0:
            raise ObjectError("no feasible disassembly direction was found")
        mean = free.mean(0)
        if np.linalg.norm(mean) < 1e-9:
            return free[0]
        return free[np.argmax(free @ (mean / np.linalg.norm(mean)))]


def sphere_directions(n: int, seed: int = 0) -> np.ndarray:
    """`n` near-uniform unit directions (a Fibonacci sphere under a seeded random rotation)."""
    i = np.arange(n) + 0.5
    polar = np.arccos(1 - 2 * i / n)
    azimuth = np.pi * (1 + 5**0.5) * i
    points = np.column_stack([np.cos(azimuth) * np.sin(polar), np.sin(azimuth) * np.sin(polar), np.cos(polar)])
    return points @ Rotation.random(random_state=seed).as_matrix().T


class _ConvexSet:
    """A piece's convex collision parts as FCL objects, with their vertices for bounds."""

    def __init__(self, hulls: Sequence[trimesh.Trimesh]):
        self.vertices = [np.asarray(h.vertices, float) for h in hulls]
        self.objects = []
        for h in hulls:
            faces = np.hstack([np.full((len(h.faces), 1), 3), h.faces]).astype(np.int32).ravel()
            self.objects.append(fcl.CollisionObject(fcl.Convex(np.asarray(h.vertices, float), len(h.faces), faces), fcl.Transform()))
        self.lo = np.array([v.min(0) for v in self.vertices])
        self.hi = np.array([v.max(0) for v in self.vertices])
        self.all_vertices = np.vstack(self.vertices)

    def move_to(self, offset: np.ndarray) -> None:
        for obj in self.objects:
            obj.setTranslation(offset)


_REQUEST = fcl.CollisionRequest(num_max_contacts=1, enable_contact=True)


def _depth(a: fcl.CollisionObject, b: fcl.CollisionObject) -> float:
    result = fcl.CollisionResult()
    if fcl.collide(a, b, _REQUEST, result) == 0:
        return -1.0
    return max(0.0, float(result.contacts[0].penetration_depth)) if result.contacts else 0.0


def _pair_depths(moving: _ConvexSet, fixed: _ConvexSet, offset: np.ndarray, margin: float) -> dict[tuple[int, int], float]:
    lo, hi = moving.lo + offset, moving.hi + offset
    overlap = np.all((lo[:, None] <= fixed.hi[None] + margin) & (hi[:, None] >= fixed.lo[None] - margin), axis=2)
    return {(int(i), int(j)): _depth(moving.objects[i], fixed.objects[j]) for i, j in np.argwhere(overlap)}


def _hulls_of(asset_or_pieces: AssetRecord | Sequence[PieceAsset] | Sequence[Sequence[trimesh.Trimesh]]) -> list[list[trimesh.Trimesh]]:
    items = asset_or_pieces.pieces if isinstance(asset_or_pieces, AssetRecord) else asset_or_pieces
    return [p.collision_meshes() if isinstance(p, PieceAsset) else list(p) for p in items]


def feasible_directions(
    asset_or_pieces: AssetRecord | Sequence[PieceAsset] | Sequence[Sequence[trimesh.Trimesh]],
    moving: int = 1,
    n_dirs: int = 500,
    *,
    seed: int = 0,
    step: float = 0.002,
    distance: float | None = None,
    tolerance: float = 0.0005,
    fixed: int | None = None,
    directions: np.ndarray | None = None,
) -> DisassemblyGT:
    """Which unit directions piece `moving` can slide along, away from piece `fixed` (default: all the
    other pieces), without collision. `step` must stay below the thinnest wall (3 mm here)."""
    hulls = _hulls_of(asset_or_pieces)
    if not 0 <= moving < len(hulls):
        raise ObjectError(f"moving piece index {moving} out of range for {len(hulls)} pieces")
    fixed_ids = tuple(i for i in range(len(hulls)) if i != moving) if fixed is None else (fixed,)
    if fixed is not None and (fixed == moving or not 0 <= fixed < len(hulls)):
        raise ObjectError(f"fixed piece index {fixed} is invalid (moving {moving}, {len(hulls)} pieces)")
    if step <= 0:
        raise ObjectError(f"step must be > 0, got {step}")
    mover = _ConvexSet(hulls[moving])
    obstacle = _ConvexSet([h for i in fixed_ids for h in hulls[i]])
    dirs = sphere_directions(n_dirs, seed) if directions is None else np.asarray(directions, float).reshape(-1, 3)
    dirs = dirs / np.linalg.norm(dirs, axis=1, keepdims=True)
    baseline = _pair_depths(mover, obstacle, np.zeros(3), margin=0.0)
    feasible = np.zeros(len(dirs), dtype=bool)
    for k, d in enumerate(dirs):
        feasible[k] = _slides_free(mover, obstacle, d, baseline, step, distance, tolerance)
    mover.move_to(np.zeros(3))
    return DisassemblyGT(dirs, feasible, float(feasible.mean()), moving, fixed_ids)


def _slides_free(mover: _ConvexSet, obstacle: _ConvexSet, d: np.ndarray, baseline: dict, step: float,
                 distance: float | None, tolerance: float) -> bool:
    clear_at = float((obstacle.all_vertices @ d).max() - (mover.all_vertices @ d).min())
    limit = clear_at if distance is None else min(distance, clear_at)
    travelled = 0.0
    while travelled < limit:
        travelled = min(travelled + step, limit)
        offset = travelled * d
        mover.move_to(offset)
        for pair, depth in _pair_depths(mover, obstacle, offset, margin=0.0).items():
            if depth > max(baseline.get(pair, 0.0), 0.0) + tolerance:
                return False
    return True


@dataclass(frozen=True)
class AlignmentPose:
    """The paper's alignment pose: the assembled object lifted and turned so the separation direction
    lies along the line between the two robots, then the pieces pulled apart along it."""

    object_pose: np.ndarray  # (4, 4) world pose of the assembled object frame after lift + rotation
    piece_poses: tuple[np.ndarray, ...]  # (4, 4) world body poses, indexed like the asset's pieces
    direction: np.ndarray  # (3,) world, unit: the moving piece moves along +direction
    tries: int


def sample_alignment_pose(
    asset: AssetRecord,
    rng: np.random.Generator,
    *,
    moving: int = 1,
    fixed: int = 0,
    assembled_pose: np.ndarray | None = None,
    direction: np.ndarray | None = None,
    lift: float = 0.25,
    separation: float = 0.08,
    robot_axis: np.ndarray = np.array([0.0, 1.0, 0.0]),
    min_alignment: float = 0.8,
    max_angle_deg: float = 45.0,
    max_tries: int = 100,
    free_yaw: bool = True,
) -> AlignmentPose:
    """As the paper's data collection: lift the assembled object by `lift`, rotate it about horizontal
    axes (uniform +-`max_angle_deg`, up to `max_tries` draws) until the separation direction has
    |component along robot_axis| > `min_alignment`, then move `moving` by +separation and `fixed` by
    -separation along it. The separation direction is `direction` (object frame; e.g. a feasible
    disassembly direction) or, as in the reference, the fixed-to-moving centroid direction.
    `free_yaw` also draws a yaw (the reference's objects arrive in random yaw; without it an object
    whose pieces lie along x could never qualify). Units: metres (the reference's 0.5/0.25 scene
    units at its 0.4 object scale correspond to ~0.25/0.08 m for our real-size objects)."""
    pose0 = np.eye(4) if assembled_pose is None else np.asarray(assembled_pose, float)
    if direction is None:
        direction = asset.pieces[moving].com - asset.pieces[fixed].com
    d_obj = np.asarray(direction, float)
    d_obj = d_obj / np.linalg.norm(d_obj)
    axis = np.asarray(robot_axis, float) / np.linalg.norm(robot_axis)
    for tries in range(1, max_tries + 1):
        angles = rng.uniform(-max_angle_deg, max_angle_deg, size=2)
        turn = Rotation.from_euler("xy", angles, degrees=True)
        if free_yaw:
            turn = Rotation.from_euler("z", rng.uniform(0, 360), degrees=True) * turn
        rotation = turn.as_matrix() @ pose0[:3, :3]
        d_world = rotation @ d_obj
        if abs(d_world @ axis) > min_alignment:
            break
    else:
        raise ObjectError(f"{asset.id}: no rotation within +-{max_angle_deg} deg aligned the separation direction with the robots' axis in {max_tries} tries")
    object_pose = np.eye(4)
    object_pose[:3, :3] = rotation
    object_pose[:3, 3] = pose0[:3, 3] + [0.0, 0.0, lift]
    poses = [object_pose.copy() for _ in asset.pieces]
    poses[moving][:3, 3] += separation * d_world
    poses[fixed][:3, 3] -= separation * d_world
    return AlignmentPose(object_pose, tuple(poses), d_world, tries)
