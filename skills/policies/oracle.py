"""The oracle planner: grasps, disassembly direction and alignment from the simulator's ground truth (the
pieces' true poses and meshes). An upper bound for the learned and heuristic planners, and a debugging
aid: when the oracle fails, the fault is in execution (IK, control, friction), not in perception.

Grasps are scored on the true mesh, at the true pose, with a box model of the Panda hand (TCP frame: z the
approach, y the finger line; fingers 20 mm wide, opening to 80 mm, 37 mm ahead of the palm; the palm behind them):
material between the pads and under pad points that span an area (skills/hand.py), pressed squarely
(surface normals along the finger line where the pads land: on a slanted face the closing fingers turn the
piece by tens of degrees), one solid piece between the pads (not two walls of a shell across a hollow),
nothing where the open fingers or the palm would be, fingertips above the table, and at the assembled pose
nothing of the other piece inside the hand; at the alignment pose the hand (fingers, palm, wrist) must stay
on its piece's side of the plane between the pieces, or the two hands would meet before the pieces do.
Among those: near the piece's centre of mass (little torque to slip), as much along the assembly motion as
possible, top-down on the table, and pointing away from the arm's base (reachable). Approaches tried per
contact point: top-down, along the inward normal, along the direction that becomes the assembly motion at
the alignment pose, its horizontal part, and the halfway blends of these."""
from __future__ import annotations

from collections.abc import Callable

import numpy as np
from pydantic import BaseModel, ConfigDict, Field
from scipy.spatial import cKDTree

from hw.backend import GroundTruth
from models.plan import AssemblyPlan, GraspPose
from models.planner import PlanningError, Policy
from perception.observation import Observation
from skills.geometry import cross, rotation_about, rotation_between, sample_surface, unit
from skills.hand import (FINGER_LEN, FINGER_OPEN_HALF, FINGER_THICK, HAND_CORNERS, HAND_ROOM_M, PAD_HALF_X,
                         PAD_HALF_Z, PALM_HALF_X, PALM_HALF_Y, PointSets, contacts_hold_without_pivot, hands_collide,
                         held_finger_half, pad_contacts, points_in_hand, pregrasp_width)

MIN_SPAN_M = 0.003  # the thinnest material the fingers pinch (a mug wall is 4-6 mm)
THIN_WALL_M = 0.012  # material no thicker than this between the pads is one wall
DENSER = 4  # where no grasp passes among the contact points sampled, this many times as many are tried
PAIR_POOL = 3  # grasps scored per arm, in multiples of n_candidates, among which to find pairs that clear
DEPTHS_M = (0.008, 0.014, 0.02)  # how far past the contact point along the approach the TCP is tried
# Every point between the pads (the box |x| <= PAD_HALF_X, |y| < FINGER_OPEN_HALF, |z| <= PAD_HALF_Z about the
# TCP) of a grasp at any of DEPTHS_M lies within this of the TCP at MID_DEPTH_M.
MID_DEPTH_M = (DEPTHS_M[0] + DEPTHS_M[-1]) / 2
NEAR_PADS_M = float(np.linalg.norm([PAD_HALF_X, FINGER_OPEN_HALF, PAD_HALF_Z])) + (DEPTHS_M[-1] - MID_DEPTH_M) + 1e-6


class OracleParams(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    samples: int = Field(200, ge=10, le=5000, description="surface points tried as contact points")
    n_candidates: int = Field(12, ge=1, le=64)
    lift_m: float = Field(0.25, ge=0.05, le=0.8, description="alignment pose height above the table")
    table_clearance_m: float = Field(0.004, ge=0.0)
    min_behind: float = Field(0.0, ge=-1.0, le=1.0, description="least cosine between the approach at the "
                              "alignment pose and the piece's assembly motion")
    seam_margin_m: float = Field(-0.015, ge=-0.05, le=0.05, description="how far the hand may reach past the "
                                 "plane between the pieces (through the object's centre, normal to the motion)")
    hand_clearance_m: float = Field(0.004, ge=0.0, description="margin around the hand for the other piece")
    pair_clearance_m: float = Field(HAND_ROOM_M, ge=0.0, description="grasp pairs whose hands clear each other "
                                    "by this much once assembled come first (skills/hand.HAND_ROOM_M)")
    min_squeeze: float = Field(0.8, ge=0.0, le=1.0, description="least |cos| between the finger line and the "
                               "surface normals where the pads press (lower: the closing turns the piece)")


def solid_between(mesh, X_WP: np.ndarray, X_WG: np.ndarray, span: tuple[float, float]) -> bool:
    """Whether the material the pads press (`span`: its y extent in the TCP frame) is one solid piece
    along the finger line, not two walls of a shell with a hollow between them: the closing fingers
    fold such a grasp (measured: a mug half pinched across its opening turned 78 deg in the hand and
    closed on one wall). A span as thin as a wall is solid by construction."""
    lo, hi = span
    if hi - lo <= THIN_WALL_M:
        return True
    ys = np.linspace(lo, hi, 7)[1:-1]
    along = X_WG[:3, 3] + np.outer(ys, X_WG[:3, 1])  # world points on the finger line, between the pads
    inside = mesh.contains((along - X_WP[:3, 3]) @ X_WP[:3, :3])
    return bool(np.mean(inside) >= 0.6)


def disassembly_direction(asset, n_dirs: int = 120) -> np.ndarray:
    """In the object frame: the direction piece 1 slides away from piece 0, the middle of the free cone
    found by `objects.disassembly` (FCL on the true collision parts); the area-weighted mean seam normal
    of piece 0 when no direction is free within the sampled ones."""
    from objects.disassembly import feasible_directions
    from objects.errors import ObjectError

    try:
        return unit(feasible_directions(asset, moving=1, n_dirs=n_dirs).central_direction())
    except ObjectError:
        pass
    p0, p1 = asset.pieces[0], asset.pieces[1]
    mesh0 = p0.mesh()
    seam = np.asarray(p0.seam_face_mask, dtype=bool)
    normal = (mesh0.face_normals[seam] * mesh0.area_faces[seam, None]).sum(axis=0) if seam.any() else np.zeros(3)
    offset = np.asarray(p1.com, float) - np.asarray(p0.com, float)
    if np.linalg.norm(normal) < 1e-9:
        return unit(offset)
    normal = unit(normal)
    return normal if normal @ offset >= 0 else -normal


def alignment_rotation(direction: np.ndarray, towards: float) -> np.ndarray:
    """A rotation taking the object-frame `direction` onto world +-y (`towards`), turned about y so the
    object's own z axis stays as upright as it can."""
    base = rotation_between(direction, np.array([0.0, towards, 0.0]))
    rolls = [rotation_about(np.array([0.0, 1.0, 0.0]), a) @ base for a in np.linspace(0, 2 * np.pi, 72, endpoint=False)]
    return max(rolls, key=lambda R: R[2, 2])


class OraclePolicy(Policy):
    name = "oracle"
    Params = OracleParams

    def __init__(self, truth: GroundTruth, asset, table_top_z: float = 0.0,
                 arm_bases: dict[str, np.ndarray] | None = None, params: OracleParams | None = None) -> None:
        self.truth, self.asset, self.table_top_z = truth, asset, table_top_z
        self.arm_bases = arm_bases or {}
        self.params = params or OracleParams()

    def plan(self, obs: Observation, arms: tuple[str, str], rng: np.random.Generator) -> AssemblyPlan:
        if len(self.asset.pieces) < 2:
            raise PlanningError(f"asset {self.asset.id} has fewer than two pieces")
        poses = self.truth.object_poses()
        names = (self.asset.pieces[0].name, self.asset.pieces[1].name)
        d_object = disassembly_direction(self.asset)
        towards = 1.0 if poses[names[1]][1, 3] >= poses[names[0]][1, 3] else -1.0
        rotation = alignment_rotation(d_object, towards)
        centre = (poses[names[0]][:3, 3] + poses[names[1]][:3, 3]) / 2
        alignment = np.eye(4)
        alignment[:3, :3] = rotation
        alignment[:3, 3] = [centre[0], 0.0, self.table_top_z + self.params.lift_m]
        d_world = rotation @ d_object
        surfaces = {name: sample_surface(self.asset.piece(name).mesh(), 3000, rng)[0] for name in names}
        pool = PAIR_POOL * self.params.n_candidates
        candidates = {arm: self.grasp_candidates(arm, name, poses[name], alignment, sign * d_world,
                                                 surfaces[other], rng, keep=pool)
                      for arm, name, other, sign in zip(arms, names, names[::-1], (1.0, -1.0))}
        candidates = self._pair(candidates, arms, {arm: poses[n] for arm, n in zip(arms, names)})
        return AssemblyPlan(grasps={arm: c[0] for arm, c in candidates.items()},
                            disassembly_dir=d_world, alignment=alignment,
                            candidates=candidates, source=self.name)

    def regrasp(self, obs: Observation, plan: AssemblyPlan, arm: str, part: str,
                rng: np.random.Generator) -> list[GraspPose]:
        """The candidates `plan` would have had for `part` at its true pose now."""
        names = (self.asset.pieces[0].name, self.asset.pieces[1].name)
        other = names[1] if part == names[0] else names[0]
        sign = 1.0 if part == names[0] else -1.0
        surface = sample_surface(self.asset.piece(other).mesh(), 3000, rng)[0]
        return self.grasp_candidates(arm, part, self.truth.object_poses()[part], plan.alignment,
                                     sign * plan.disassembly_dir, surface, rng)

    def grasp_candidates(self, arm: str, part: str, X_WP: np.ndarray, alignment: np.ndarray,
                         motion: np.ndarray, other: np.ndarray, rng: np.random.Generator,
                         relaxed: bool = False, keep: int | None = None, samples: int | None = None
                         ) -> list[GraspPose]:
        """Up to `keep` (default n_candidates) scored grasps of `part` (at X_WP) for `arm`, best first.
        `motion`: the world direction the piece moves to assemble, at the alignment pose; `other`: the
        other piece's surface points (object frame). When nothing passes among `samples` contact points
        (default `params.samples`), `DENSER` times as many are tried, then `relaxed`: the hand may cross
        the plane between the pieces (a piece that offers few grasps, a rim or a flat shard, had none in
        200 points on 3 of 6 tries in a row and ran out of pick's retries)."""
        keep = keep or self.params.n_candidates
        samples = samples or self.params.samples
        piece = self.asset.piece(part)
        mesh = piece.mesh()
        cloud, cloud_normals = sample_surface(mesh, 3000, rng)
        cloud_w = cloud @ X_WP[:3, :3].T + X_WP[:3, 3]
        cloud_nw = cloud_normals @ X_WP[:3, :3].T
        contacts, normals = sample_surface(mesh, samples, rng)
        contacts_w = contacts @ X_WP[:3, :3].T + X_WP[:3, 3]
        normals_w = normals @ X_WP[:3, :3].T
        com_w = X_WP[:3, :3] @ np.asarray(piece.com, float) + X_WP[:3, 3]
        other_w = other @ X_WP[:3, :3].T + X_WP[:3, 3]  # where the other piece would be, assembled to this one
        behind_w = X_WP[:3, :3] @ alignment[:3, :3].T @ motion  # the assembly motion, seen on the table
        centre = np.mean([np.asarray(p.com, float) for p in self.asset.pieces[:2]], axis=0)
        seam = (float(behind_w @ (X_WP[:3, :3] @ centre + X_WP[:3, 3])), behind_w)  # the plane between the pieces
        size = float(np.linalg.norm(mesh.extents))
        tree = cKDTree(cloud_w)
        scored: list[tuple[float, GraspPose, tuple[float, float]]] = []
        for contact, normal in zip(contacts_w, normals_w):
            for approach in self._approaches(normal, behind_w):
                behind = float(approach @ behind_w)  # the approach at the alignment pose, along the motion
                if behind < self.params.min_behind and not relaxed:
                    continue
                x0 = unit(np.cross(approach, [0.0, 0.0, 1.0])) if abs(approach[2]) < 0.99 else np.array([1.0, 0, 0])
                poses = self._grasp_poses(contact, approach, x0)
                # see NEAR_PADS_M; in the cloud's order, so that the sums below add the same numbers in the same order
                near = np.sort(tree.query_ball_point(contact + MID_DEPTH_M * approach, NEAR_PADS_M))
                checked = self._pads_hold(poses, cloud_w[near], cloud_nw[near], squeeze_matters=not relaxed)
                for X, (between, span, squeeze) in zip(poses, checked):
                    if between is None:
                        continue
                    score = self._score(X, between, span, squeeze, cloud_w, other_w, com_w, size, alignment, X_WP,
                                        behind, None if relaxed else seam, arm)
                    if score is not None:
                        scored.append((score, GraspPose(part, X, contact, score), span))
        if not scored and samples < DENSER * self.params.samples:  # more points first
            return self.grasp_candidates(arm, part, X_WP, alignment, motion, other, rng, relaxed, keep,
                                         DENSER * self.params.samples)
        if not scored and not relaxed:  # better a grasp that may meet the other hand than none
            return self.grasp_candidates(arm, part, X_WP, alignment, motion, other, rng, relaxed=True, keep=keep,
                                         samples=samples)
        if not scored:
            raise PlanningError(f"oracle: no collision-free grasp on {part!r} with material between the fingers "
                                "and the hand behind the piece at the alignment pose")
        scored.sort(key=lambda s: -s[0])
        spans = {id(g): span for _, g, span in scored}
        chosen = self._spread([g for _, g, _ in scored], [], keep,
                              lambda g: solid_between(mesh, X_WP, g.X_WG, spans[id(g)])) or \
            self._spread([g for _, g, _ in scored], [], keep)  # better a grasp across a hollow than none
        if len(chosen) < keep and not relaxed:
            # Too few for pick to find a reachable one: after them, the best grasps that may meet the other hand.
            chosen = self._spread(self.grasp_candidates(arm, part, X_WP, alignment, motion, other, rng,
                                                        relaxed=True, keep=keep), chosen, keep)
        return chosen

    def _pair(self, candidates: dict[str, list[GraspPose]], arms: tuple[str, str],
              pieces: dict[str, np.ndarray]) -> dict[str, list[GraspPose]]:
        """The first n_candidates of each arm's list, the grasps that go together first: once assembled,
        the two hands (their fingers closed on the pieces) must not overlap; their relative pose is fixed
        by the grasps alone, so no alignment pose can cure a clash. Pairs clear by `pair_clearance_m` come
        first, then those clear by `hand_clearance_m`, each in the order of their grasps' ranks summed; the
        grasps in no clear pair follow, in score order."""
        n = self.params.n_candidates
        in_object = {arm: [np.linalg.inv(pieces[arm]) @ g.X_WG for g in candidates[arm]] for arm in arms}
        points = {part: np.asarray(self.asset.piece(part).mesh().vertices, dtype=float)  # where the fingers stop
                  for part in {g.part for arm in arms for g in candidates[arm]}}
        halves = {arm: [held_finger_half((points[g.part] - X[:3, 3]) @ X[:3, :3])
                        for g, X in zip(candidates[arm], in_object[arm])] for arm in arms}
        first, second = arms
        roomy = {(i, j): not hands_collide(a, b, self.params.pair_clearance_m, (ha, hb))
                 for i, (a, ha) in enumerate(zip(in_object[first], halves[first]))
                 for j, (b, hb) in enumerate(zip(in_object[second], halves[second]))
                 if not hands_collide(a, b, self.params.hand_clearance_m, (ha, hb))}
        pairs = sorted(roomy, key=lambda pair: (not roomy[pair], sum(pair)))
        out = {}
        for k, arm in enumerate(arms):
            order = list(dict.fromkeys([pair[k] for pair in pairs] + list(range(len(candidates[arm])))))
            out[arm] = [candidates[arm][i] for i in order[:n]]
        return out

    @staticmethod
    def _spread(ranked: list[GraspPose], chosen: list[GraspPose], count: int,
                keep: Callable[[GraspPose], bool] | None = None) -> list[GraspPose]:
        """`chosen` extended by the `ranked` grasps (those `keep` accepts), no two within 1 cm and 20 deg,
        up to `count`."""
        chosen = list(chosen)
        for grasp in ranked:
            if len(chosen) >= count:
                break
            if all(np.linalg.norm(grasp.X_WG[:3, 3] - g.X_WG[:3, 3]) > 0.01
                   or grasp.approach @ g.approach < np.cos(np.radians(20)) for g in chosen) and \
                    (keep is None or keep(grasp)):
                chosen.append(grasp)
        return chosen

    @staticmethod
    def _approaches(normal: np.ndarray, behind: np.ndarray) -> list[np.ndarray]:
        """Top-down, the inward normal, the assembly motion, its horizontal part (the motion itself may
        point up from the table: then only a horizontal approach comes from behind) and their halfway
        blends; never from below."""
        down = np.array([0.0, 0.0, -1.0])
        base = [down, unit(-normal), unit(behind)]
        level = np.array([behind[0], behind[1], 0.0])
        if np.linalg.norm(level) > 0.2 * np.linalg.norm(behind):
            base.append(unit(level))
        blends = [a + b for i, a in enumerate(base) for b in base[i + 1:] if np.linalg.norm(a + b) > 1e-3]
        out: list[np.ndarray] = []
        for a in [*base, *(unit(b) for b in blends)]:
            if a[2] <= 0.0 and all(a @ b < 0.995 for b in out):
                out.append(a)
        return out

    @staticmethod
    def _grasp_poses(contact: np.ndarray, approach: np.ndarray, x0: np.ndarray) -> np.ndarray:
        """(len(DEPTHS_M) * 6, 4, 4): the TCP poses tried for one contact point and approach: each depth past
        the contact, the finger line turned about the approach in 30 deg steps."""
        turns = [rotation_about(approach, angle) @ x0 for angle in np.radians(np.arange(0, 180, 30))]
        rotations = [np.column_stack([x, cross(approach, x), approach]) for x in turns]
        poses = np.tile(np.eye(4), (len(DEPTHS_M) * len(rotations), 1, 1))
        poses[:, :3, :3] = np.tile(rotations, (len(DEPTHS_M), 1, 1))
        poses[:, :3, 3] = contact + np.repeat(DEPTHS_M, len(rotations))[:, None] * approach
        return poses

    def _pads_hold(self, poses: np.ndarray, points_w: np.ndarray, normals_w: np.ndarray, squeeze_matters: bool
                   ) -> list[tuple[np.ndarray | None, tuple[float, float], float]]:
        """Per TCP pose (G, 4, 4), the checks of the material between the pads, which turn most grasps down,
        all poses at once: (the points between the pads in the TCP frame, None if a check fails; their
        (lowest, highest) y; the squeeze). Material between the pads, its width pinchable, pressed over an
        area (no line to pivot about), squarely where `squeeze_matters`. `points_w`/`normals_w`: the piece's
        points near the pads (NEAR_PADS_M)."""
        R, t = poses[:, :3, :3], poses[:, :3, 3]
        q = (points_w[None] - t[:, None]) @ R  # (G, P, 3) in each TCP frame
        pads = (np.abs(q[..., 0]) <= PAD_HALF_X) & (np.abs(q[..., 2]) <= PAD_HALF_Z) & \
            (np.abs(q[..., 1]) < FINGER_OPEN_HALF)  # between the fingers
        y = q[..., 1]
        lo = np.where(pads, y, np.inf).min(axis=1)
        hi = np.where(pads, y, -np.inf).max(axis=1)
        ok = (pads.sum(axis=1) >= 5) & (hi - lo >= MIN_SPAN_M) & (hi - lo <= 2 * FINGER_OPEN_HALF - 0.012)
        owner, index = np.nonzero(pads & ok[:, None])
        sets = PointSets(q[owner, index], owner, len(poses))
        ok &= contacts_hold_without_pivot(pad_contacts(sets))  # else the piece would pivot about a line of pad points
        squeeze, between = np.zeros(len(poses)), {}
        for g in np.flatnonzero(ok):
            between[g] = q[g][pads[g]]
            squeeze[g] = self._squeeze(between[g][:, 1], np.abs(normals_w[pads[g]] @ R[g][:, 1]), lo[g], hi[g])
        ok &= (squeeze >= self.params.min_squeeze) | (not squeeze_matters)  # else the closing fingers turn it
        return [(between[g] if ok[g] else None, (float(lo[g]), float(hi[g])), float(squeeze[g]))
                for g in range(len(poses))]

    def _score(self, X_WG: np.ndarray, between: np.ndarray, span: tuple[float, float], squeeze: float,
               cloud_w: np.ndarray, other_w: np.ndarray, com_w: np.ndarray, size: float,
               alignment: np.ndarray, X_WP: np.ndarray, behind: float, seam: tuple[float, np.ndarray] | None,
               arm: str) -> float | None:
        """The score of a grasp whose pads hold (`_pads_hold`: `between`, `span`, `squeeze`), None if it
        fails a check of the rest of the hand."""
        R, t = X_WG[:3, :3], X_WG[:3, 3]
        span_lo, span_hi = span
        p = (cloud_w - t) @ R  # the whole piece in the gripper frame
        x, y, z = p[:, 0], p[:, 1], p[:, 2]
        open_half = pregrasp_width(between) / 2  # as far as `pick` opens the fingers for it
        finger_band = (np.abs(x) <= PAD_HALF_X + 0.002) & (z >= -FINGER_LEN) & (z <= PAD_HALF_Z)
        if np.any(finger_band & (np.abs(y) >= open_half - 0.003) & (np.abs(y) <= open_half + FINGER_THICK)):
            return None  # the open fingers would land on the piece
        if np.any((z < -FINGER_LEN) & (np.abs(x) <= PALM_HALF_X) & (np.abs(y) <= PALM_HALF_Y)):
            return None  # the palm would
        if seam is not None and float(np.max((HAND_CORNERS @ R.T + t) @ seam[1])) > seam[0] + self.params.seam_margin_m:
            return None  # at the alignment pose the hand would reach across to the other piece's side
        if seam is not None and points_in_hand((other_w - X_WG[:3, 3]) @ X_WG[:3, :3], self.params.hand_clearance_m):
            return None  # assembled, the other piece would run into this hand
        corners = np.array([[sx * PALM_HALF_X, sy * (FINGER_OPEN_HALF + FINGER_THICK), sz]
                            for sx in (-1, 1) for sy in (-1, 1) for sz in (PAD_HALF_Z, -FINGER_LEN)])
        if (corners @ R.T + t)[:, 2].min() < self.table_top_z + self.params.table_clearance_m:
            return None
        centring = abs(span_hi + span_lo) / 2
        score = -np.linalg.norm(t - com_w) / size - 2.0 * centring / FINGER_OPEN_HALF - 1.0 * (1 + R[2, 2])
        score += 1.0 * behind + 2.0 * squeeze
        X_align = alignment @ np.linalg.inv(X_WP) @ X_WG  # at the alignment pose, no slip assumed
        base = self.arm_bases.get(arm)
        if base is not None:
            outward = X_align[:3, 3] - base
            outward[2] = 0.0
            score += 0.5 * float(X_align[:3, 2] @ unit(outward))
        score -= 0.5 * max(0.0, float(X_align[2, 2]))  # approaching upwards there is awkward
        return float(score)

    @staticmethod
    def _squeeze(y: np.ndarray, normal_along_y: np.ndarray, lo: float, hi: float, band: float = 0.002) -> float:
        """How squarely the pads press: on each side, the mean |cos| between the surface normal and the
        finger line over the outermost material (the worse side counts). 1: faces normal to the closing,
        which the pads clamp without turning the piece."""
        sides = (y <= lo + band, y >= hi - band)
        return float(min(normal_along_y[side].mean() for side in sides))
