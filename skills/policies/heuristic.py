"""The paper's data-collection heuristics (PAPER.md "Data-collection heuristics") at real scale.

Grasp: a random visible point of the part, an approach axis tilted min(30, |N(0, 25)|) (+-3) deg from the
inward normal in a random direction, never approaching from below; a random gripper x-axis orthogonal
to it, and the candidates made by turning that x-axis in 60 deg steps. Alignment: the assembled object
(the imaginary shape, else the observed parts) lifted above the parts and turned about horizontal axes
until its separation direction lies along the world y axis, the line between the two robots.
"""
from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from perception.observation import Observation, PartCloud
from skills.plan import AssemblyPlan, GraspPose
from skills.policy import PlanningError, Policy


class HeuristicParams(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    approach_sigma_deg: float = Field(25.0, ge=0, description="sigma of the tilt from the inward normal")
    approach_max_deg: float = Field(30.0, ge=0, le=90, description="the tilt is capped here")
    approach_jitter_deg: float = Field(3.0, ge=0, le=10)
    max_approach_up: float = Field(0.0, ge=-1, le=1, description="largest allowed z of the approach axis "
                                   "(0: horizontal at most, never from below)")
    grasp_depth_m: float = Field(0.01, ge=0, le=0.05, description="TCP this far past the contact point")
    min_clearance_m: float = Field(0.01, ge=0, description="grasp points at least this high above the part's "
                                   "lowest observed point (the fingers must not hit the table)")
    n_candidates: int = Field(6, ge=1, le=36)
    candidate_step_deg: float = Field(60.0, gt=0, le=180)
    tries: int = Field(100, ge=1, le=10000, description="samples per grasp and per alignment rotation")
    lift_m: float = Field(0.3, ge=0, le=1.0, description="alignment pose height above the parts' midpoint")
    max_tilt_deg: float = Field(45.0, ge=0, le=90, description="random turn about each horizontal axis")
    min_abs_y: float = Field(0.8, ge=0, le=1, description="required |y| of the turned separation direction")


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _random_perpendicular(v: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    while True:
        r = rng.normal(size=3)
        r -= r.dot(v) * v
        if np.linalg.norm(r) > 1e-6:
            return _unit(r)


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues: rotation by `angle` rad about unit `axis`."""
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def _rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest rotation taking unit `a` onto unit `b`."""
    axis = np.cross(a, b)
    s, c = np.linalg.norm(axis), float(np.dot(a, b))
    if s < 1e-9:
        if c > 0:
            return np.eye(3)
        return _rotation(_unit(np.cross(a, [1.0, 0, 0] if abs(a[0]) < 0.9 else [0, 1.0, 0])), np.pi)
    return _rotation(axis / s, np.arctan2(s, c))


def _pose(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, :3], pose[:3, 3] = rotation, translation
    return pose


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
        return _unit(np.cos(np.radians(tilt)) * inward + np.sin(np.radians(tilt)) * side)

    def grasp_candidates(self, part: str, cloud: PartCloud, rng: np.random.Generator) -> list[GraspPose]:
        p = self.params
        eligible = np.flatnonzero(self.graspable(cloud))
        if len(eligible) == 0:
            raise PlanningError(f"part {part!r}: no observed point can be grasped without approaching from below")
        for _ in range(p.tries):
            index = int(rng.choice(eligible))
            approach = self._approach(-_unit(cloud.normals[index]), rng)
            if approach[2] <= p.max_approach_up:
                break
        else:
            raise PlanningError(f"part {part!r}: {p.tries} sampled approach axes all pointed up from below")
        contact = np.asarray(cloud.points[index], dtype=np.float64)
        x_axis = _random_perpendicular(approach, rng)
        position = contact + p.grasp_depth_m * approach
        candidates = []
        for k in range(p.n_candidates):
            x_k = _rotation(approach, np.radians(k * p.candidate_step_deg)) @ x_axis
            rotation = np.column_stack([x_k, np.cross(approach, x_k), approach])
            candidates.append(GraspPose(part=part, X_WG=_pose(rotation, position), contact_point=contact))
        return candidates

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
        separation = _unit(separation)
        target = (observed[0] + observed[1]) / 2 + np.array([0.0, 0.0, p.lift_m])
        yaw = np.eye(3)
        if np.linalg.norm(separation[:2]) > 1e-6:  # turn about z first so the tilts have a chance
            horizontal = np.array([separation[0], separation[1], 0.0])
            yaw = _rotation_between(_unit(horizontal), np.array([0.0, towards_second, 0.0]))
        limit = np.radians(p.max_tilt_deg)
        for _ in range(p.tries):
            tilt = (_rotation(np.array([1.0, 0, 0]), rng.uniform(-limit, limit))
                    @ _rotation(np.array([0, 1.0, 0]), rng.uniform(-limit, limit)))
            rotation = tilt @ yaw
            if (rotation @ separation)[1] * towards_second > p.min_abs_y:
                break
        else:  # e.g. a vertical seam: tilts of 45 deg cannot reach |y| > 0.8; take the direct turn
            rotation = _rotation_between(separation, np.array([0.0, towards_second, 0.0]))
        alignment = _pose(rotation, target) @ _pose(np.eye(3), -centre)
        return _unit(rotation @ separation), alignment

    # -- the plan ------------------------------------------------------------------------------------
    def plan(self, obs: Observation, arms: tuple[str, str], rng: np.random.Generator) -> AssemblyPlan:
        if len(obs.parts) < 2:
            raise PlanningError(f"need two observed parts, got {sorted(obs.parts)}")
        names = (list(obs.parts)[0], list(obs.parts)[1])
        candidates = {arm: self.grasp_candidates(name, obs.parts[name], rng) for arm, name in zip(arms, names)}
        direction, alignment = self.alignment(obs, names, rng)
        return AssemblyPlan(
            grasps={arm: options[0] for arm, options in candidates.items()},
            disassembly_dir=direction, alignment=alignment,
            affordance={name: self.graspable(obs.parts[name]).astype(np.float64) for name in names},
            candidates=candidates, source=self.name)
