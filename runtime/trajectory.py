"""Jerk-limited joint trajectories with ruckig's online generator: every commanded arm motion goes
through here, so velocity, acceleration and jerk stay within the configured (datasheet) limits.

ruckig ignores position limits, so targets are clamped to the joint range before they reach it and
each output is clamped again as a last line of defence. The generator is re-seeded with its own
previous output each tick (not with the measured state), which keeps the command smooth."""
from __future__ import annotations

import numpy as np
from ruckig import ControlInterface, InputParameter, OutputParameter, Result, Ruckig

from hw.config import LimitsConfig


class TrajectoryError(RuntimeError):
    pass


class JointTrajectory:
    def __init__(self, dt: float, limits: LimitsConfig, q0: np.ndarray):
        self.dofs = len(limits.velocity)
        # No waypoint capacity: in the open-source build that would try to reach a cloud API (STACK.md).
        self._otg = Ruckig(self.dofs, dt)
        self._inp = InputParameter(self.dofs)
        self._out = OutputParameter(self.dofs)
        self._v_max = np.asarray(limits.velocity, dtype=float)
        self._a_max = np.asarray(limits.acceleration, dtype=float)
        self._j_max = np.asarray(limits.jerk, dtype=float)
        self.q_min, self.q_max = limits.q_min(), limits.q_max()
        self._set_limits(1.0)
        self.q = np.clip(np.asarray(q0, dtype=float), self.q_min, self.q_max)
        self.dq = np.zeros(self.dofs)
        self.ddq = np.zeros(self.dofs)
        self._inp.current_position = self.q.tolist()
        self._inp.current_velocity = [0.0] * self.dofs
        self._inp.current_acceleration = [0.0] * self.dofs
        self.hold()
        self.finished = True

    def _set_limits(self, speed: float, accel: float | None = None) -> None:
        self._inp.max_velocity = (self._v_max * speed).tolist()
        # By default acceleration and jerk scale less than velocity: a slow move should still start crisply.
        accel = np.sqrt(speed) if accel is None else accel
        self._inp.max_acceleration = (self._a_max * accel).tolist()
        self._inp.max_jerk = (self._j_max * accel).tolist()

    @property
    def target(self) -> np.ndarray:
        return np.asarray(self._inp.target_position)

    def move_to(self, q_target: np.ndarray, speed: float = 1.0, accel: float | None = None) -> bool:
        """Aim at `q_target` (clamped into the joint range) at `speed` x the velocity limits and `accel` x
        the acceleration and jerk limits (default sqrt(speed)). Returns False when the target had to be
        clamped, so a caller can report an unreachable goal."""
        if not 0.0 < speed <= 1.0:
            raise ValueError(f"speed must be in (0, 1], got {speed}")
        if accel is not None and not 0.0 < accel <= 1.0:
            raise ValueError(f"accel must be in (0, 1], got {accel}")
        q_target = np.asarray(q_target, dtype=float)
        if q_target.shape != (self.dofs,) or not np.all(np.isfinite(q_target)):
            raise TrajectoryError(f"joint target must be {self.dofs} finite values, got {q_target}")
        clamped = np.clip(q_target, self.q_min, self.q_max)
        self._inp.control_interface = ControlInterface.Position
        self._inp.target_position = clamped.tolist()
        self._inp.target_velocity = [0.0] * self.dofs
        self._inp.target_acceleration = [0.0] * self.dofs
        self._set_limits(speed, accel)
        self.finished = False
        return bool(np.allclose(clamped, q_target))

    def hold(self) -> None:
        """Come to rest as fast as the limits allow, then stay there (used for stops and faults)."""
        self._inp.control_interface = ControlInterface.Velocity
        self._inp.target_velocity = [0.0] * self.dofs
        self._inp.target_acceleration = [0.0] * self.dofs
        self._inp.target_position = self.q.tolist()
        self._set_limits(1.0)
        self.finished = False

    def step(self) -> None:
        result = self._otg.update(self._inp, self._out)
        if result not in (Result.Working, Result.Finished):
            raise TrajectoryError(f"ruckig failed: {result}")
        q = np.asarray(self._out.new_position)
        self.dq = np.asarray(self._out.new_velocity)
        self.ddq = np.asarray(self._out.new_acceleration)
        self.q = np.clip(q, self.q_min, self.q_max)
        if not np.array_equal(q, self.q):
            self.dq = np.where(q == self.q, self.dq, 0.0)
        self._out.pass_to_input(self._inp)
        self.finished = result == Result.Finished
