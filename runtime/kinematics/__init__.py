"""The controller's kinematic model of the two Pandas: forward kinematics of the TCP and of every link,
the TCP Jacobian, and inverse kinematics. It holds its own arms-only Drake plant (no sim objects), so
it serves any backend, real robots included.

IK first rejects a pose out of the arm's reach without iterating (`reach.py`: a provable bound). Then
it runs damped least squares on the TCP Jacobian from the seed, with the joints clamped into the
configured limits at every iteration (the solution stays close to the seed, which keeps motions short).
Where that stalls (near a joint limit, far targets; it stops as soon as its progress could not reach the
tolerances in the iterations left) Drake's `InverseKinematics` solves the constrained problem: TCP
position and orientation within the tolerances, joints within the limits, the smallest squared distance
to the seed. Random restarts of both come last. The answer depends on nothing but the arm, the target,
the seed and the tolerances (the restarts' generator is seeded afresh), so the latest answers are kept and
an identical question is answered from them.
"""
from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.geometry import Mesh, Role
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.multibody.tree import Frame, JacobianWrtVariable, ModelInstanceIndex
from pydrake.solvers import Solve
from pydrake.systems.framework import DiagramBuilder
from scipy.linalg.lapack import dgesv

from hw.config import ArmConfig
from hw.panda import limits
from hw.panda.model import ARM_JOINTS, LINKS, add_panda, tcp_frame
from runtime.kinematics.reach import PandaReach

IK_MAX_ITERATIONS = 200
IK_RESTARTS = 6
IK_DAMPING = 1e-2
IK_MAX_STEP_RAD = 0.3
IK_STALL_WINDOW = 40  # iterations
IK_STALL_MARGIN = 4.0
IK_MEMO_SIZE = 4096  # answers kept (a search asks the same target from the same seed again and again)


@dataclass(frozen=True)
class LinkVisual:
    """One visual mesh of a link: the file, its pose in the link frame, its colour (RGBA in [0, 1])."""

    mesh_path: Path
    X_LG: np.ndarray  # (4, 4)
    rgba: tuple[float, float, float, float]


class _TcpModel:
    """One arm's TCP pose and Jacobian on the shared plant, with no more Python around the two Drake
    queries than they need (IK's descent makes hundreds of them a call)."""

    def __init__(self, plant, context, instance: ModelInstanceIndex, tcp: Frame):
        self._plant, self._ctx, self._instance, self._tcp = plant, context, instance, tcp
        self._q = np.zeros(9)  # the fingers stay closed: they do not move the TCP
        self._v_start = plant.GetJointByName(ARM_JOINTS[0], instance).velocity_start()
        self._origin = np.zeros(3)

    def pose(self, q: np.ndarray) -> np.ndarray:
        """World pose (4x4) of the TCP at the 7 arm joints `q`."""
        self._q[:7] = q
        self._plant.SetPositions(self._ctx, self._instance, self._q)
        return self._tcp.CalcPoseInWorld(self._ctx).GetAsMatrix4()

    def jacobian(self) -> np.ndarray:
        """(6, 7) world spatial-velocity Jacobian of the TCP at the joints of the last `pose` call."""
        world = self._plant.world_frame()
        J = self._plant.CalcJacobianSpatialVelocity(self._ctx, JacobianWrtVariable.kV, self._tcp, self._origin,
                                                    world, world)
        return J[:, self._v_start : self._v_start + 7]

    def joint_origins(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World origins (7, 3) of the arm's joints and the TCP pose (4x4) at `q`."""
        X_WG = self.pose(q)
        joints = [self._plant.GetJointByName(name, self._instance) for name in ARM_JOINTS]
        return np.array([j.frame_on_child().CalcPoseInWorld(self._ctx).translation() for j in joints]), X_WG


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
        self._tcp_models = {arm: _TcpModel(plant, self._ctx, instance, self._tcp[arm])
                            for arm, instance in self._instances.items()}
        self._reach = {arm: PandaReach.measure(model.joint_origins, self._q_min[3], self._q_max[3])
                       for arm, model in self._tcp_models.items()}
        self._memo: OrderedDict[tuple, np.ndarray | None] = OrderedDict()

    def _check_arm(self, arm: str) -> None:
        if arm not in self._instances:
            raise KeyError(f"unknown arm '{arm}' (the kinematic model has {list(self._instances)})")

    def _tcp_model(self, arm: str) -> _TcpModel:
        self._check_arm(arm)
        return self._tcp_models[arm]

    def _set(self, arm: str, q: np.ndarray, gripper_width: float = 0.0) -> None:
        self._check_arm(arm)
        q = np.asarray(q, dtype=float)
        if q.shape == (7,):
            q = np.r_[q, gripper_width / 2, gripper_width / 2]
        _arm_joints(arm, q)
        self._plant.SetPositions(self._ctx, self._instances[arm], q)

    # -- forward kinematics -----------------------------------------------------------------------------
    def tcp_pose(self, arm: str, q: np.ndarray) -> np.ndarray:
        """World pose (4x4) of the arm's TCP at joint positions `q` (7, or 9 with the fingers)."""
        return self._tcp_model(arm).pose(_arm_joints(arm, q))

    def jacobian(self, arm: str, q: np.ndarray) -> np.ndarray:
        """(6, 7) spatial-velocity Jacobian of the TCP in the world frame: rows angular (3) then linear (3)."""
        model = self._tcp_model(arm)
        model.pose(_arm_joints(arm, q))
        return model.jacobian()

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
        self._check_arm(arm)
        X_WG_target = np.asarray(X_WG_target, dtype=float)
        seed = np.clip(np.asarray(q_seed, dtype=float), self._q_min, self._q_max)
        key = (arm, X_WG_target.tobytes(), seed.tobytes(), float(pos_tol), float(rot_tol_rad))
        if key in self._memo:
            self._memo.move_to_end(key)
        else:
            self._memo[key] = self._solve(arm, X_WG_target, seed, pos_tol, rot_tol_rad)
            if len(self._memo) > IK_MEMO_SIZE:
                self._memo.popitem(last=False)
        q = self._memo[key]
        return None if q is None else q.copy()

    def _solve(self, arm: str, X_WG_target: np.ndarray, seed: np.ndarray, pos_tol: float,
               rot_tol_rad: float) -> np.ndarray | None:
        if self._reach[arm].excludes(X_WG_target, pos_tol, rot_tol_rad):
            return None
        rng = np.random.default_rng(0)
        for attempt in range(IK_RESTARTS):
            start = seed if attempt == 0 else np.clip(
                seed + rng.normal(0.0, 0.5, 7), self._q_min, self._q_max
            )
            q = self._descend(arm, X_WG_target, start, pos_tol, rot_tol_rad)
            if q is None:
                q = self._optimise(arm, X_WG_target, start, pos_tol, rot_tol_rad)
            if q is not None:
                return q
        return None

    def _optimise(
        self, arm: str, X_WG_target: np.ndarray, seed: np.ndarray, pos_tol: float, rot_tol: float
    ) -> np.ndarray | None:
        """Drake's InverseKinematics on this arm's 7 joints (the other joints fixed where they are)."""
        plant, instance = self._plant, self._instances[arm]
        target = RigidTransform(X_WG_target)
        self._set(arm, seed)
        ik = InverseKinematics(plant, with_joint_limits=False)
        q_all = ik.q()
        start = plant.GetPositions(self._ctx).copy()
        arm_index = plant.GetPositionsFromArray(instance, np.arange(plant.num_positions(), dtype=float))[:7].astype(int)
        lower, upper = start.copy(), start.copy()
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
        error_p, _, angle = _tcp_error(X_WG_target, self._tcp_model(arm).pose(q))
        return q if _in_tolerances(error_p, angle, pos_tol, rot_tol) <= 1.0 else None

    def _descend(
        self, arm: str, X_WG_target: np.ndarray, q: np.ndarray, pos_tol: float, rot_tol: float
    ) -> np.ndarray | None:
        """Damped least squares from `q`; None once it has used its iterations or has stalled."""
        model = self._tcp_model(arm)
        damping = IK_DAMPING**2 * np.eye(6)
        best_errors = []  # the smallest error so far, in tolerances, after each iteration
        for iteration in range(IK_MAX_ITERATIONS):
            error_p, error_r, angle = _tcp_error(X_WG_target, model.pose(q))
            error = _in_tolerances(error_p, angle, pos_tol, rot_tol)
            if error <= 1.0:
                return q
            best_errors.append(min(error, best_errors[-1]) if best_errors else error)
            if _stalled(best_errors, IK_MAX_ITERATIONS - iteration):
                return None
            J = model.jacobian()
            # LAPACK's LU solve directly: numpy's `linalg.solve` calls the same routine with 10x the overhead.
            _, _, x, _ = dgesv(J @ J.T + damping, np.concatenate((error_r, error_p)))
            dq = J.T @ x
            norm = math.sqrt(dq @ dq)
            if norm > IK_MAX_STEP_RAD:
                dq *= IK_MAX_STEP_RAD / norm
            q = np.minimum(np.maximum(q + dq, self._q_min), self._q_max)
        return None


def _tcp_error(X_WG_target: np.ndarray, X_WG: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """The TCP's position error (3,), rotation error as axis times angle (3,), and the angle."""
    error_r, angle = rotation_vector(X_WG_target[:3, :3] @ X_WG[:3, :3].T)
    return X_WG_target[:3, 3] - X_WG[:3, 3], error_r, angle


def _in_tolerances(error_p: np.ndarray, angle: float, pos_tol: float, rot_tol: float) -> float:
    """The larger of the position and the orientation error, each in its tolerance: <= 1 is a solution."""
    return max(math.sqrt(error_p @ error_p) / pos_tol, angle / rot_tol)


def _stalled(best_errors: list[float], iterations_left: int) -> bool:
    """True if the descent's recent progress, even at IK_STALL_MARGIN times its rate over the last
    IK_STALL_WINDOW iterations, would not bring the error (> 1 tolerance) down to 1 in the iterations left.
    A stalled descent goes to the constrained solver (from the same start) at once instead of after all
    its iterations, which changes the answer only where a slow descent would still have converged."""
    if len(best_errors) <= IK_STALL_WINDOW:
        return False
    needed = math.log(best_errors[-1])
    rate = math.log(best_errors[-1 - IK_STALL_WINDOW] / best_errors[-1]) / IK_STALL_WINDOW
    return needed > IK_STALL_MARGIN * rate * iterations_left


def rotation_vector(R: np.ndarray) -> tuple[np.ndarray, float]:
    """Axis times angle of the rotation matrix `R`, and the angle in [0, pi], the way Drake's
    `RotationMatrix.ToAngleAxis` computes them (through the quaternion, robust near pi)."""
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = R.tolist()
    trace = m00 + m11 + m22
    if trace >= m00 and trace >= m11 and trace >= m22:
        w, x, y, z = 1.0 + trace, m21 - m12, m02 - m20, m10 - m01
    elif m00 >= m11 and m00 >= m22:
        w, x, y, z = m21 - m12, 1.0 - (trace - 2.0 * m00), m01 + m10, m02 + m20
    elif m11 >= m22:
        w, x, y, z = m02 - m20, m01 + m10, 1.0 - (trace - 2.0 * m11), m12 + m21
    else:
        w, x, y, z = m10 - m01, m02 + m20, m12 + m21, 1.0 - (trace - 2.0 * m22)
    sin_half = math.sqrt(x * x + y * y + z * z)  # both scaled by the same unnormalised length
    if sin_half == 0.0:
        return np.zeros(3), 0.0
    angle = 2.0 * math.atan2(sin_half, abs(w))
    scale = angle / sin_half if w >= 0.0 else -angle / sin_half
    return np.array((x * scale, y * scale, z * scale)), angle


def _arm_joints(arm: str, q: np.ndarray) -> np.ndarray:
    """The 7 arm joints of `q` (7 arm joints, or 9 with the fingers)."""
    q = np.asarray(q, dtype=float)
    if q.shape not in ((7,), (9,)):
        raise ValueError(f"arm '{arm}': joint positions must have 7 (arm) or 9 (arm + fingers) entries, got {q.shape}")
    return q[:7]
