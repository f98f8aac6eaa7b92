"""`cap_close`: close a bottle with its cap (objects variant `bottle_cap`: piece_0 the bottle, piece_1 the cap).

Phases, in one skill: (1) both arms pick at once: the arm nearer the bottle grasps its body from the
side, the other arm grasps the cap from above; (2) the cap arm takes the cap `hover_m` above `meet_xy`,
then the bottle arm lifts the bottle `bottle_lift_m` and carries it upright along a straight line to
`meet_xy`, under the cap, and stands it on the table there; (3) the neck is measured in the hand; (4) the
cap arm brings the cap `approach_m` above the neck with the cap's axis along the neck's, lowers it at
`insert_speed_mps` until contact is felt (the external torque estimate or the TCP lagging its goal) or
the planned depth is reached, opens, backs off and presses the cap down with the closed fingertips.

Why one skill rather than three states: the phases share measurements (which arm holds what, the cap's
pose in the hand, the neck's axis) that only make sense together, and the two picks run in parallel. A
retry resumes: a bottle or cap already held stays held (`ctx.task.cap_close`), so a state retry
only redoes what failed.

The cap fits over the neck with ~1.2 mm radial clearance, so the lateral error at the rim must stay under
that. Commands are therefore corrected by the measured tracking error (encoder TCP vs goal) before the
descent. A descent blocked well above the seated height (the cap's wall on the rim) lifts a little and
probes the next point of a spiral (`search_*`), the usual peg-in-hole search.

`heuristic` measures everything from the camera's clouds: the bottle's axis and rim from circle fits of
its cloud's slices, the cap's centre and top from its top disc. `oracle` reads the simulator's truth (the
pieces' poses, the asset's meshes) and re-reads the cap's in-hand pose before the descent.

A rotationally symmetric cap seated at any turn about the neck axis is closed: `seating_error` measures
axial and radial offset and the tilt of the axes, ignoring that turn."""
from __future__ import annotations

from typing import ClassVar, Generator

import numpy as np

from hw.panda import limits as panda
from models.planner import PlanningError
from skills.base import Result, Run, Skill
from skills.cap_close.grasps import YAWS_DEG, bottle_grasps, cap_grasp_height, cap_grasps, neck_keepout
from skills.cap_close.insertion import descend, release_and_press, spiral
from skills.cap_close.params import CapCloseParams
from skills.cap_close.upright import SEATED_TOP_ABOVE_RIM_M, Upright
from skills.geometry import interpolated, inverse, turn_about_z
from skills.motion import (Reaction, close_grippers, hold_where_measured, move_grippers, move_until_blocked,
                           solve_ik_within_limits, stream_tcp)

ARM_LINKS_OVER_TABLE = ("panda_link3", "panda_link4", "panda_link5", "panda_link6")  # link7 sits at the TCP's height
LINK_TABLE_CLEARANCE_M = 0.1  # their origins this far above the table (the wrist's links are ~8 cm across)
SET_DOWN_EXTRA_M = 0.005  # set-down goal below the table contact: blocked there, then held
SEARCH_BACKOFF_M = 0.003  # a blocked probe backs up this far before the next
MAX_JOINT_STEP_RAD = 1.0  # a pick's via -> pre-grasp -> grasp moves stay this close in every joint
CARRY_CHECKS = 4  # points of the carry's line a bottle grasp is checked at
CARRY_REPLAN_S = 0.02  # the carry's line is re-solved this often
CARRY_GRACE_S = 2.0  # past its planned duration a carry that has not arrived was held back


class CapCloseSkill(Skill):
    """Shared execution; subclasses say how the bottle and the cap are measured."""

    skill = "cap_close"
    impl: ClassVar[str] = ""
    Params = CapCloseParams

    # -- measurement (per implementation) ---------------------------------------------------------------
    def pieces(self) -> tuple[str, str]:
        """(bottle, cap) piece names: the asset's convention (piece_0 the bottle) when it is known."""
        asset = self.ctx.task.asset
        if asset is not None:
            if asset.kind != "bottle_cap":
                raise PlanningError(f"cap_close needs a bottle_cap object (scene.object.variant), got {asset.kind!r}")
            return asset.pieces[0].name, asset.pieces[1].name
        return "piece_0", "piece_1"

    def measure(self, part: str, role: str) -> Upright:
        raise NotImplementedError

    def measure_in_hand(self, role: str, arm: str, X_GK_at_grasp: np.ndarray) -> np.ndarray:
        """X_GK now (the piece's top frame in the measured TCP frame); by default as measured at the grasp."""
        return X_GK_at_grasp

    # -- execution -------------------------------------------------------------------------------------
    def run(self) -> Run:
        ctx, p = self.ctx, self.params
        try:
            bottle, cap = self.pieces()
            yield from ctx.wait(p.settle_s)
            roles = self._roles(bottle, cap)
        except PlanningError as exc:
            return Result.fail(f"planning: {exc}")
        held = ctx.task.cap_close.held
        ctx.task.parts = {roles["bottle"]: bottle, roles["cap"]: cap}
        if len(held) < 2:
            why = yield from self._pick(roles, {"bottle": bottle, "cap": cap}, held)
            if why:
                return Result.fail(why)
        why = yield from self._meet(roles, held)
        if why:
            return Result.fail(why)
        try:
            neck = self.measure(bottle, "bottle")
        except PlanningError as exc:
            return Result.fail(f"measuring the neck: {exc}")
        ctx.log(f"cap_close: rim at {np.round(neck.top, 4).tolist()}, axis tilt "
                f"{np.degrees(np.arccos(neck.axis[2])):.1f} deg")
        if ctx.state(roles["cap"]).gripper_width < p.min_finger_gap_m:
            held.pop("cap")  # a retry picks it up again
            return Result.fail(f"{roles['cap']} lost the cap before the insertion")
        return (yield from self._insert(roles["cap"], neck, held["cap"]))

    def _roles(self, bottle: str, cap: str) -> dict[str, str]:
        """Which arm takes which piece: the bottle goes to the arm whose base is nearer to it."""
        ctx = self.ctx
        if ctx.task.cap_close.roles is not None:
            return ctx.task.cap_close.roles
        where = self.measure(bottle, "bottle").top[:2]
        distance = {a.name: float(np.linalg.norm(np.asarray(a.base.xyz[:2]) - where)) for a in ctx.cfg.arms}
        near = min(distance, key=distance.get)
        roles = {"bottle": near, "cap": next(a for a in ctx.arms if a != near)}
        ctx.task.cap_close.roles = roles
        return roles

    # -- phase 1: the picks -----------------------------------------------------------------------------
    def _pick(self, roles: dict[str, str], parts: dict[str, str], held: dict[str, np.ndarray]) -> Generator[None, None, str]:
        ctx, p = self.ctx, self.params
        todo = [role for role in ("bottle", "cap") if role not in held]
        plans: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, Upright]] = {}
        table = ctx.cfg.scene.table.top_z
        try:
            shapes = {role: self.measure(parts[role], role) for role in todo}
            # the cap's top above its hand's TCP: as held, or as it will be grasped
            cap_top = -held["cap"][2, 3] if "cap" in held else shapes["cap"].top[2] - cap_grasp_height(
                p, table, shapes["cap"])
            for role in todo:
                arm, shape = roles[role], shapes[role]
                options = (bottle_grasps(p, table, np.asarray(ctx.cfg.arm(arm).base.xyz, dtype=float), shape,
                                         neck_keepout(p, cap_top))
                           if role == "bottle" else cap_grasps(p, table, shape))
                for X in options:
                    pre = X.copy()
                    pre[:3, 3] -= p.pregrasp_m * X[:3, 2]
                    via = pre.copy()
                    via[2, 3] = max(pre[2, 3], shape.top[2] + 0.08)
                    q_via = self._ik_clear(arm, via, None)
                    q_pre = None if q_via is None else self._ik_clear(arm, pre, q_via, near=True)
                    q_grasp = None if q_pre is None else self._ik_clear(arm, X, q_pre, near=True)
                    if q_grasp is not None and (role == "cap" or self._carried(arm, X, shape, q_grasp) is not None):
                        plans[role] = (X, q_via, q_pre, q_grasp, shape)
                        break
                else:
                    return f"no reachable {role} grasp for {arm} ({len(options)} tried)"
        except PlanningError as exc:
            return f"planning the grasps: {exc}"
        arms = {roles[r]: r for r in todo}
        ctx.log("cap_close: grasps " + ", ".join(f"{roles[r]} {r} at {np.round(plans[r][0][:3, 3], 3).tolist()}" for r in todo))
        yield from move_grippers(ctx, {arm: (panda.GRIPPER_WIDTH_MAX, None) for arm in arms})
        for index in (1, 2):  # above the pre-grasp, then the pre-grasp
            if not (yield from move_until_blocked(ctx, {roles[r]: plans[r][index] for r in todo}, p.speed)):
                return "an arm was held back on its way to the pre-grasp"
        ctx.log("cap_close: at the pre-grasps")
        if not (yield from move_until_blocked(ctx, {roles[r]: plans[r][3] for r in todo}, p.approach_speed)):
            ctx.log("cap_close: an approach was blocked before its grasp pose; closing there", "WARN")
        yield from close_grippers(ctx, {roles[r]: p.grasp_force_n if r == "bottle" else p.cap_grasp_force_n for r in todo})
        tcp = {r: ctx.tcp_pose(roles[r]) for r in todo}
        goals = {}
        for r in todo:
            lifted = tcp[r].copy()
            lifted[2, 3] += p.bottle_lift_m if r == "bottle" else 0.06
            q = solve_ik_within_limits(ctx, roles[r], lifted, ctx.state(roles[r]).q)
            if q is None:
                return f"no IK solution to lift the {r}"
            goals[roles[r]] = q
        yield from move_until_blocked(ctx, goals, p.approach_speed)
        ctx.log("cap_close: lifted")
        problems = []
        for r in todo:
            width = ctx.state(roles[r]).gripper_width
            if width < p.min_finger_gap_m:
                ctx.set_gripper(roles[r], panda.GRIPPER_WIDTH_MAX)
                problems.append(f"{roles[r]}: fingers closed to {width * 1000:.1f} mm on the {r}: nothing grasped")
                continue
            X_GK = inverse(tcp[r]) @ plans[r][4].frame()
            if r == "cap":  # the closing fingers centre the cap between them
                X_GK[1, 3] = 0.0
            held[r] = X_GK
        if problems:
            return "; ".join(problems)
        return ""

    def _carried(self, arm: str, X_WG: np.ndarray, shape: Upright, seed: np.ndarray) -> np.ndarray | None:
        """The joint goal that carries the bottle grasped at X_WG (lifted, its rim over meet_xy), if the arm
        can follow `_carry`'s straight line there: IK at CARRY_CHECKS points along it, each near the last."""
        p = self.params
        lifted = X_WG.copy()
        lifted[2, 3] += p.bottle_lift_m
        goal = lifted.copy()
        goal[:3, 3] += np.r_[np.asarray(p.meet_xy) - shape.top[:2], 0.0]
        q = self._ik_clear(arm, lifted, seed, near=True)
        for s in np.linspace(0.0, 1.0, CARRY_CHECKS + 1)[1:]:
            if q is None:
                return None
            q = self._ik_clear(arm, interpolated(lifted, goal, float(s)), q, near=True)
        return q

    def _ik_clear(self, arm: str, X: np.ndarray, seed: np.ndarray | None, near: bool = False) -> np.ndarray | None:
        """IK within the limits whose wrist and forearm stay clear of the table (low side grasps can put
        the elbow or wrist into it; the kinematics know no obstacles). `near`: also within
        MAX_JOINT_STEP_RAD of `seed` on every joint, so the joint move there from `seed` is the short
        motion it looks like (another IK branch would swing the wrist through the table on the way)."""
        q = solve_ik_within_limits(self.ctx, arm, X, seed)
        if q is None or (near and seed is not None and float(np.max(np.abs(q - seed))) > MAX_JOINT_STEP_RAD):
            return None
        table = self.ctx.cfg.scene.table.top_z
        links = self.ctx.kinematics.link_poses(arm, q)
        low = min(links[name][2, 3] for name in ARM_LINKS_OVER_TABLE)
        return q if low >= table + LINK_TABLE_CLEARANCE_M else None

    # -- phase 2: bottle to the meeting point, cap above it --------------------------------------------
    def _meet(self, roles: dict[str, str], held: dict[str, np.ndarray]) -> Generator[None, None, str]:
        ctx, p = self.ctx, self.params
        b_arm, c_arm = roles["bottle"], roles["cap"]
        X_WG = ctx.tcp_pose(b_arm)
        X_WK = X_WG @ self.measure_in_hand("bottle", b_arm, held["bottle"])
        shift = np.r_[np.asarray(p.meet_xy) - X_WK[:2, 3], 0.0]
        bottle_goal = X_WG.copy()
        bottle_goal[:3, 3] += shift
        rim = X_WK[:3, 3] + shift
        q_b = solve_ik_within_limits(ctx, b_arm, bottle_goal)
        if q_b is None:
            return f"no IK solution to carry the bottle to meet_xy {p.meet_xy}"
        X_GK = self.measure_in_hand("cap", c_arm, held["cap"])
        wait = self._cap_goal(c_arm, Upright(rim, np.array([0.0, 0.0, 1.0]), 0.0, np.zeros((0, 2))), X_GK, p.hover_m)
        if wait is None:
            return f"no IK solution for {c_arm} to hold the cap {p.hover_m} m above the neck"
        # the cap first: a joint move, whose path could cross the carried bottle's; then the bottle below it
        if not (yield from move_until_blocked(ctx, {c_arm: wait[1]}, p.carry_speed)):
            return f"{c_arm} was held back on its way above the meeting point"
        why = yield from self._carry(b_arm, X_WG, bottle_goal)
        if why:
            return why
        if p.set_down:  # back on the table, still held: the table carries the push of the insertion
            down = bottle_goal.copy()
            down[2, 3] -= p.bottle_lift_m + SET_DOWN_EXTRA_M
            q_down = self._ik_clear(b_arm, down, q_b)
            if q_down is None:
                return "no IK solution to set the bottle down at meet_xy"
            yield from move_until_blocked(ctx, {b_arm: q_down}, p.approach_speed)
            hold_where_measured(ctx, [b_arm])  # stand, do not press
        ctx.log("cap_close: bottle at the meeting point, cap above it")
        yield from ctx.wait(p.settle_s)
        return ""

    def _carry(self, arm: str, start: np.ndarray, goal: np.ndarray) -> Generator[None, None, str]:
        """Carry the lifted bottle along the straight line from `start` to `goal` (TCP poses) at carry_mps:
        a joint-space move between them sags by centimetres mid-way, enough for the bottle's foot to strike
        the table and turn it in the hand."""
        ctx, p = self.ctx, self.params
        duration = max(float(np.linalg.norm(goal[:3, 3] - start[:3, 3])) / p.carry_mps, 0.1)

        def along(elapsed_s: float) -> float:
            s = min(elapsed_s / duration, 1.0)
            return s * s * (3.0 - 2.0 * s)  # smoothstep: starts and stops at rest

        def arrived(elapsed_s: float) -> str:
            return "arrived" if elapsed_s >= duration and ctx.arrived(arm, 5e-3) else ""

        def overdue(elapsed_s: float) -> str:
            return f"{arm} was held back carrying the bottle" if elapsed_s > duration + CARRY_GRACE_S else ""

        def unreachable(_stuck: list[str], elapsed_s: float) -> str:
            return f"no IK solution for {arm} carrying the bottle past {along(elapsed_s):.0%} of the way"

        why = yield from stream_tcp(ctx, [arm], lambda elapsed_s: {arm: interpolated(start, goal, along(elapsed_s))},
                                    CARRY_REPLAN_S, [], [Reaction(arrived), Reaction(overdue)], unreachable,
                                    accel=float(np.sqrt(p.carry_speed)))
        return "" if why == "arrived" else why

    def _cap_goal(self, arm: str, neck: Upright, X_GK: np.ndarray, height: float, seed: np.ndarray | None = None,
                  precise: bool = False, yaws_deg: tuple[float, ...] = YAWS_DEG
                  ) -> tuple[np.ndarray, np.ndarray, float] | None:
        """(X_WG, q, yaw) that put the cap's top `height` above its seated place on `neck`, its axis along
        the neck's: the first turn about the axis (of `yaws_deg`; the bottle's own turn first, where known)
        with an IK solution."""
        seated = neck.frame()
        seated[:3, 3] = neck.top + neck.axis * (SEATED_TOP_ABOVE_RIM_M + height)
        for yaw in yaws_deg:
            X_WG = seated @ turn_about_z(np.radians(yaw)) @ inverse(X_GK)
            q = solve_ik_within_limits(self.ctx, arm, X_WG, seed, precise)
            if q is not None:
                return X_WG, q, yaw
        return None

    # -- phase 3: insertion -----------------------------------------------------------------------------
    def _insert(self, arm: str, neck: Upright, X_GK_at_grasp: np.ndarray) -> Generator[None, None, Result]:
        ctx, p = self.ctx, self.params
        X_GK = self.measure_in_hand("cap", arm, X_GK_at_grasp)
        above = self._cap_goal(arm, neck, X_GK, p.approach_m, precise=True)
        if above is None:
            return Result.fail(f"no IK solution for {arm} with the cap {p.approach_m} m above the neck")
        X_above, q_above, yaw = above
        if not (yield from move_until_blocked(ctx, {arm: q_above}, p.speed)):
            return Result.fail(f"{arm} was held back on its way above the neck")
        yield from ctx.wait(p.settle_s)
        # correct the tracking error the encoders show (the controller's steady-state offset)
        X_GK = self.measure_in_hand("cap", arm, X_GK_at_grasp)
        above = self._cap_goal(arm, neck, X_GK, p.approach_m, q_above, precise=True, yaws_deg=(yaw,))  # same turn
        X_above = above[0] if above else X_above
        offset = X_above[:3, 3] - ctx.tcp_pose(arm)[:3, 3]
        ctx.log(f"cap_close: tracking error above the neck {np.round(offset * 1000, 2).tolist()} mm")
        base = X_above.copy()
        base[:3, 3] += offset
        axis = neck.axis
        descended, height_left = 0.0, p.approach_m
        for probe in range(p.search_probes + 1):
            lateral = spiral(probe, p.search_step_m, axis)
            start, end = base.copy(), base.copy()
            start[:3, 3] += lateral - axis * descended
            end[:3, 3] += lateral - axis * (p.approach_m + p.overshoot_m)
            depth = descended + (yield from descend(ctx, p, arm, start, end))
            height_left = p.approach_m - depth  # of the cap's top above seated
            if height_left <= p.seated_tol_m:
                ctx.log(f"cap_close: stopped {height_left * 1000:.1f} mm from seated (probe {probe})")
                break
            ctx.log(f"cap_close: blocked {height_left * 1000:.1f} mm above seated (probe {probe})", "WARN")
            if p.search_step_m == 0.0:
                break
            descended = max(0.0, depth - SEARCH_BACKOFF_M)
        if height_left > p.seated_tol_m:
            return Result.fail(f"the cap stopped {height_left * 1000:.1f} mm above seated")
        yield from release_and_press(ctx, p, arm, axis, cap_top_above_tcp=-X_GK[2, 3])
        return self.verdict(arm, neck)

    def verdict(self, arm: str, neck: Upright) -> Result:
        """Whether the cap is seated, by this implementation's own measurement."""
        raise NotImplementedError
