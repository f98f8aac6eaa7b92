"""How each `align` implementation measures X_G_P, the pose of the piece's model frame in its hand:
`heuristic`/`service` with the camera (the imaginary-shape part registered onto what the camera sees of
the held piece, seeded by the latest measurement, at first the registration on the table carried with
the hand), `oracle` from the simulator."""
from __future__ import annotations

import numpy as np

from models.planner import PlanningError
from perception.observation import PartCloud
from skills.align.skill import AlignSkill
from skills.geometry import inverse
from skills.observation import observe_parts
from skills.piece_poses import register_held, register_on_table


class HeuristicAlign(AlignSkill):
    impl = "heuristic"

    def measure_in_hand(self, parts: dict[str, str]) -> dict[str, np.ndarray]:
        ctx, p = self.ctx, self.params
        task = ctx.task
        first, imaginary = task.plan_observation, task.imaginary_points
        if first is None or not all(part in imaginary for part in parts.values()):
            raise PlanningError("no first observation / imaginary shape from pick")
        on_table = register_on_table(ctx, first)  # kept from pick, else registered now
        views = self._views(list(parts.values())) if p.in_hand_from == "camera" else {}
        last = task.in_hand_measured
        out = {}
        for arm, part in parts.items():
            tcp_grasp = task.tcp_at_grasp[arm]
            # the latest measurement of this grasp, else the registration on the table, carried with the hand
            grasp, X_GP = last.get(arm, (None, None))
            if grasp is None or not np.array_equal(grasp, tcp_grasp):
                X_GP = inverse(tcp_grasp) @ on_table[part]
            out[arm] = X_GP
            if (seen := views.get(part)) is None:
                continue
            guess = ctx.tcp_pose(arm) @ X_GP
            X_WP, fit = register_held(ctx, arm, part, seen, guess, p.max_icp_rms_m)  # searched around if it slipped
            if X_WP is None:  # the view does not fit (the hand hides too much): keep the carried pose
                ctx.log(f"align: {part!r} in {arm}'s hand: {fit}; in-hand pose carried with the hand", "WARN")
                continue
            out[arm] = inverse(ctx.tcp_pose(arm)) @ X_WP
            last[arm] = (tcp_grasp, out[arm])
        return out

    def _views(self, parts: list[str]) -> dict[str, PartCloud]:
        """part -> what the camera sees of it now; a piece its hand hides is left out (its pose is then
        carried with the hand: paper eq. 2 with a rigid grasp)."""
        frame = self.ctx.camera_frame()
        try:
            return dict(observe_parts(self.ctx, frame=frame).parts)
        except PlanningError:
            pass
        views = {}
        for part in parts:
            try:
                views[part] = observe_parts(self.ctx, [part], frame).parts[part]
            except PlanningError as exc:
                self.ctx.log(f"align: in-hand pose of {part!r} carried with the hand ({exc})", "WARN")
        return views


class ServiceAlign(HeuristicAlign):
    """The same measurement and eq. 2; the plan (M, direction) came from the inference service at pick."""

    impl = "service"


class LearnedAlign(HeuristicAlign):
    """The same measurement and eq. 2; the plan (M, direction) came from the learned policy at pick."""

    impl = "learned"


class OracleAlign(AlignSkill):
    impl = "oracle"
    uses_truth = True

    def resting_pose(self, part: str) -> np.ndarray:
        if self.ctx.truth is None:
            raise PlanningError("the oracle needs the simulator's ground truth")
        return self.ctx.truth.object_poses()[part]

    def measure_in_hand(self, parts: dict[str, str]) -> dict[str, np.ndarray]:
        if self.ctx.truth is None:
            raise PlanningError("the oracle needs the simulator's ground truth")
        poses = self.ctx.truth.object_poses()
        return {arm: inverse(self.ctx.tcp_pose(arm)) @ poses[part] for arm, part in parts.items()}
