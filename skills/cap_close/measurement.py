"""How each `cap_close` implementation measures the bottle and the cap and judges the seating:
`heuristic` from the camera's clouds, `oracle` from the simulator's truth (the pieces' poses, the
asset's meshes), which also re-reads the cap's pose in the hand before the descent."""
from __future__ import annotations

import numpy as np

from models.planner import PlanningError
from perception.observation import Observation
from skills.base import Result
from skills.cap_close.skill import CapCloseSkill
from skills.cap_close.upright import (SEATED_TOP_ABOVE_RIM_M, Upright, bottle_from_cloud, cap_from_cloud, seating_error,
                                      upright_from_truth)
from skills.geometry import inverse
from skills.observation import observe_parts


class HeuristicCapClose(CapCloseSkill):
    impl = "heuristic"

    def _observe(self) -> Observation:
        return observe_parts(self.ctx)

    def measure(self, part: str, role: str) -> Upright:
        obs = self._observe()
        points = obs.parts[part].points
        if role == "bottle":
            return bottle_from_cloud(points)
        return cap_from_cloud(points, self.ctx.cfg.scene.table.top_z)

    def verdict(self, arm: str, neck: Upright) -> Result:
        _, cap = self.pieces()
        try:
            seen = cap_from_cloud(self._observe().parts[cap].points, neck.bottom_z, axis=neck.axis)
        except (PlanningError, KeyError) as exc:
            return Result.fail(f"checking the cap: {exc}")
        offset = seen.top - neck.top
        axial = float(offset @ neck.axis) - SEATED_TOP_ABOVE_RIM_M
        radial = float(np.linalg.norm(offset - (offset @ neck.axis) * neck.axis))
        text = f"cap top {axial * 1000:+.1f} mm from seated, {radial * 1000:.1f} mm off the neck axis (camera)"
        self.ctx.recorder.scalars("/task/cap_close/seat_error_mm", [1000 * axial, 1000 * radial])  # runtime review
        # no cap sits below seated: a top seen lower is the camera's error (caps seated by the sim's truth read
        # up to 4.2 mm low against the rim measured before), so twice the tolerance below; one that fell off
        # reads centimetres lower
        if -2.0 * self.params.seated_tol_m <= axial <= self.params.seated_tol_m and radial <= 0.005:
            return Result.ok(f"capped: {text}")
        return Result.fail(f"not seated: {text}")


class OracleCapClose(CapCloseSkill):
    impl = "oracle"
    uses_truth = True

    def _truth(self):
        if self.ctx.truth is None or self.ctx.task.asset is None:
            raise PlanningError("the oracle needs the simulator's ground truth and the scene's asset")
        return self.ctx.truth, self.ctx.task.asset

    def _vertices(self, part: str) -> np.ndarray:
        return np.asarray(self._truth()[1].piece(part).mesh().vertices)

    def measure(self, part: str, role: str) -> Upright:
        truth, _ = self._truth()
        return upright_from_truth(truth.object_poses()[part], self._vertices(part))

    def measure_in_hand(self, role: str, arm: str, X_GK_at_grasp: np.ndarray) -> np.ndarray:
        bottle, cap = self.pieces()
        part = bottle if role == "bottle" else cap
        return inverse(self.ctx.tcp_pose(arm)) @ self.measure(part, role).frame()

    def verdict(self, arm: str, neck: Upright) -> Result:
        bottle, cap = self.pieces()
        poses = self.ctx.truth.object_poses()
        axial, radial, tilt = seating_error(poses[bottle], poses[cap], float(self._vertices(cap)[:, 2].max()))
        text = f"cap {axial * 1000:+.1f} mm axial, {radial * 1000:.1f} mm radial, {tilt:.1f} deg from seated (truth)"
        self.ctx.recorder.scalars("/task/cap_close/seat_error_mm", [1000 * axial, 1000 * radial])  # runtime review
        if abs(axial) <= self.params.seated_tol_m and radial <= 0.002 and tilt <= 5.0:
            return Result.ok(f"capped: {text}")
        return Result.fail(f"not seated: {text}")
