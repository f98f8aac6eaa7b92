"""The controller's kinematic model of the two Pandas: forward kinematics of the TCP and of every link,
the TCP Jacobian, and inverse kinematics. It holds its own arms-only Drake plant (no sim objects), so
it serves any backend, real robots included.

IK first runs damped least squares on Drake's TCP Jacobian from the seed, with the joints clamped into
the configured limits at every iteration (~1-2 ms, and the solution stays close to the seed, which keeps
motions short). Where that stalls (near a joint limit, far targets) Drake's `InverseKinematics` solves
the constrained problem: TCP position and orientation within the tolerances, joints within the limits,
the smallest squared distance to the seed. Random restarts of both come last.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.geometry import Mesh, Role
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.solvers import Solve
from pydrake.systems.framework import DiagramBuilder

from hw.config import ArmConfig
from hw.panda import limits
from hw.panda.model import LINKS, add_panda, tcp_frame

IK_MAX_ITERATIONS = 200
IK_RESTARTS = 6
IK_DAMPING = 1e-2
IK_MAX_STEP_RAD = 0.3


@dataclass(frozen=True)
class LinkVisual:
    """One visual mesh of a link: the file, its pose in the link frame, its colour (RGBA in [0, 1])."""

    mesh_path: Path
    X_LG: np.ndarray  # (4, 4)
    rgba: tuple[float, float, float, float]


class Kinematics:
    def __init__(self, arms: list[ArmConfig], q_min: np.ndarray | None = None, q_max: np.ndarray | None = None):
        """`q_min`/`q_max` bound IK solutions (default: the Panda datasheet range)."""
        builder = DiagramBuilder()
        # A discrete SAP plant only because the fingers' coupler constraint needs one; it is never stepped.
        plant, self._scene_graph = AddMultibodyPlant(
            MultibodyPlantConfig(time_step=1e-3, discrete_contact_approximation="lagged"), builder
        )
        self._instances = {arm.name: add_panda(plant, arm.name, arm.base.matrix()) for arm in arms}
        plant.Finalize()
        self._diagram = builder.Build()
        self._plant = plant
        self._root = self._diagram.CreateDefaultContext()
        self._ctx = plant.GetMyMutableContextFromRoot(self._root)
        self._tcp = {arm: tcp_frame(plant, inst) for arm, inst in self._instances.items()}
        self._q_min = limits.Q_MIN if q_min is None else np.asarray(q_min, dtype=float)
        self._q_max = limits.Q_MAX if q_max is None else np.asarray(q_max, dtype=float)
        self.arms = tuple(self._instances)

    def _set(self, arm: str, q: np.ndarray, gripper_width: float = 0.0) -> None:
        if arm not in self._instances:
            raise KeyError(f"unknown arm '{arm}' (the kinematic model has {list(self._instances)})")
        q = np.asarray(q, dtype=float)
        if q.shape == (7,):
            q = np.r_[q, gripper_width / 2, gripper_width / 2]
        elif q.shape != (9,):
            raise ValueError(f"arm '{arm}': joint positions must have 7 (arm) or 9 (arm + fingers) entries, got {q.shape}")
        self._plant.SetPositions(self._ctx, self._instances[arm], q)

    # -- forward kinematics -----------------------------------------------------------------------------
    def tcp_pose(self, arm: str, q: np.ndarray) -> np.ndarray:
        """World pose (4x4) of the arm's TCP at joint positions `q` (7,)."""
        self._set(arm, q)
        return self._tcp[arm].CalcPoseInWorld(self._ctx).GetAsMatrix4()

    def jacobian(self, arm: str, q: np.ndarray) -> np.ndarray:
        """(6, 7) spatial-velocity Jacobian of the TCP in the world frame: rows angular (3) then linear (3)."""
        self._set(arm, q)
        return self._jacobian(arm)

    def _jacobian(self, arm: str) -> np.ndarray:
        J = self._plant.CalcJacobianSpatialVelocity(
            self._ctx,
            JacobianWrtVariable.kV,
            self._tcp[arm],
            np.zeros(3),
            self._plant.world_frame(),
            self._plant.world_frame(),
        )
        start = self._plant.GetJointByName("panda_joint1", self._instances[arm]).velocity_start()
        return J[:, start : start + 7]

    def link_poses(self, arm: str, q: np.ndarray, gripper_width: float | None = None) -> dict[str, np.ndarray]:
        """World pose (4x4) of every link, from 7 arm joints plus `gripper_width`, or from all 9 joints."""
        self._set(arm, q, 0.0 if gripper_width is None else gripper_width)
        instance = self._instances[arm]
        return {
            link: self._plant.GetBodyByName(link, instance).EvalPoseInWorld(self._ctx).GetAsMatrix4()
            for link in LINKS
        }

    def link_visuals(self) -> dict[str, dict[str, list[LinkVisual]]]:
        """Per arm, per link: the visual meshes to draw it with (`link_poses` places them)."""
        inspector = self._scene_graph.model_inspector()
        out: dict[str, dict[str, list[LinkVisual]]] = {}
        for arm, instance in self._instances.items():
            out[arm] = {}
            for link in LINKS:
                visuals = []
                for gid in self._plant.GetVisualGeometriesForBody(self._plant.GetBodyByName(link, instance)):
                    shape = inspector.GetShape(gid)
                    if not isinstance(shape, Mesh):
                        continue
                    props = inspector.GetProperties(gid, Role.kIllustration)
                    rgba = (1.0, 1.0, 1.0, 1.0)
                    if props is not None and props.HasProperty("phong", "diffuse"):
                        rgba = tuple(float(c) for c in props.GetProperty("phong", "diffuse").rgba)
                    visuals.append(LinkVisual(Path(shape.source().path()), inspector.GetPoseInFrame(gid).GetAsMatrix4(), rgba))
                out[arm][link] = visuals
        return out

    # -- inverse kinematics -----------------------------------------------------------------------------
    def solve_ik(
        self,
        arm: str,
        X_WG_target: np.ndarray,
        q_seed: np.ndarray,
        pos_tol: float = 1e-3,
        rot_tol_rad: float = np.radians(1.0),
    ) -> np.ndarray | None:
        """Joint positions (7,) within the limits that put the TCP at `X_WG_target` within the tolerances,
        starting from `q_seed`; None if none was found."""
        target = RigidTransform(np.asarray(X_WG_target, dtype=float))
        seed = np.clip(np.asarray(q_seed, dtype=float), self._q_min, self._q_max)
        rng = np.random.default_rng(0)
        for attempt in range(IK_RESTARTS):
            start = seed if attempt == 0 else np.clip(
                seed + rng.normal(0.0, 0.5, 7), self._q_min, self._q_max
            )
            q = self._descend(arm, target, start, pos_tol, rot_tol_rad)
            if q is None:
                q = self._optimise(arm, target, start, pos_tol, rot_tol_rad)
            if q is not None:
                return q
        return None

    def _optimise(
        self, arm: str, target: RigidTransform, seed: np.ndarray, pos_tol: float, rot_tol: float
    ) -> np.ndarray | None:
        """Drake's InverseKinematics on this arm's 7 joints (the other joints fixed where they are)."""
        plant, instance = self._plant, self._instances[arm]
        ik = InverseKinematics(plant, with_joint_limits=False)
        q_all = ik.q()
        fixed = plant.GetPositions(self._ctx).copy()
        start = fixed.copy()
        plant.SetPositionsInArray(instance, np.r_[seed, plant.GetPositions(self._ctx, instance)[7:]], start)
        arm_index = plant.GetPositionsFromArray(instance, np.arange(plant.num_positions(), dtype=float))[:7].astype(int)
        lower, upper = fixed.copy(), fixed.copy()
        lower[arm_index], upper[arm_index] = self._q_min, self._q_max
        prog = ik.get_mutable_prog()
        prog.AddBoundingBoxConstraint(lower, upper, q_all)
        p = target.translation()
        ik.AddPositionConstraint(self._tcp[arm], np.zeros(3), plant.world_frame(), p - pos_tol / 2, p + pos_tol / 2)
        ik.AddOrientationConstraint(plant.world_frame(), target.rotation(), self._tcp[arm],
                                    RigidTransform().rotation(), rot_tol / 2)
        prog.AddQuadraticErrorCost(np.eye(7), seed, q_all[arm_index])
        result = Solve(prog, start)
        if not result.is_success():
            return None
        q = np.clip(result.GetSolution(q_all)[arm_index], self._q_min, self._q_max)
        return self._verified(arm, q, target, pos_tol, rot_tol)

    def _verified(self, arm: str, q: np.ndarray, target: RigidTransform, pos_tol: float, rot_tol: float
                  ) -> np.ndarray | None:
        self._set(arm, q)
        X = self._tcp[arm].CalcPoseInWorld(self._ctx)
        ok = (np.linalg.norm(target.translation() - X.translation()) <= pos_tol
              and (target.rotation() @ X.rotation().inverse()).ToAngleAxis().angle() <= rot_tol)
        return q if ok else None

    def _descend(
        self, arm: str, target: RigidTransform, q: np.ndarray, pos_tol: float, rot_tol: float
    ) -> np.ndarray | None:
        R_target = target.rotation()
        p_target = target.translation()
        for _ in range(IK_MAX_ITERATIONS):
            self._set(arm, q)
            X = self._tcp[arm].CalcPoseInWorld(self._ctx)
            e_p = p_target - X.translation()
            aa = (R_target @ X.rotation().inverse()).ToAngleAxis()
            e_r = aa.axis() * aa.angle()
            if np.linalg.norm(e_p) <= pos_tol and aa.angle() <= rot_tol:
                return q
            J = self._jacobian(arm)
            e = np.r_[e_r, e_p]
            dq = J.T @ np.linalg.solve(J @ J.T + IK_DAMPING**2 * np.eye(6), e)
            norm = np.linalg.norm(dq)
            if norm > IK_MAX_STEP_RAD:
                dq *= IK_MAX_STEP_RAD / norm
            q = np.clip(q + dq, self._q_min, self._q_max)
        return None

