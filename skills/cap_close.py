"""`cap_close`: close a bottle with its cap (objects variant `bottle_cap`: piece_0 the bottle, piece_1 the cap).

Phases, in one skill: (1) both arms pick at once: the arm nearer the bottle grasps its body from the
side, the other arm grasps the cap from above; (2) the bottle arm lifts the bottle `bottle_lift_m` and
carries it upright to `meet_xy`, the cap arm waits above; (3) the neck is measured in the hand; (4) the
cap arm brings the cap `approach_m` above the neck with the cap's axis along the neck's, lowers it at
`insert_speed_mps` until contact is felt (the external torque estimate or the TCP lagging its goal) or
the planned depth is reached, opens, backs off and presses the cap down with the closed fingertips.

Why one skill rather than three states: the phases share measurements (which arm holds what, the cap's
pose in the hand, the neck's axis) that only make sense together, and the two picks run in parallel. A
retry resumes: a bottle or cap already held stays held (blackboard `cap_close/held`), so a state retry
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

from dataclasses import dataclass
from typing import Annotated, ClassVar, Generator

import numpy as np
from pydantic import Field

from hw.panda import limits as panda
from perception.observation import Observation
from skills.base import Result, Run, Skill, SkillParams
from skills.pick import inverse, move_or_block, observe_parts, solve_ik_within_limits
from skills.policy import PlanningError

HELD_KEY = "cap_close/held"  # blackboard: role ("bottle" | "cap") -> X_GK, its top frame in the TCP frame at the grasp
ROLES_KEY = "cap_close/roles"  # blackboard: role -> arm
PARTS_KEY = "parts"  # blackboard (as skills.pick): arm -> piece name, read by the verdict
FINGERTIP_BELOW_TCP_M = 0.0115  # the pads' lowest point below the TCP (hw/panda/model.py pad grid)
SEATED_TOP_ABOVE_RIM_M = 0.0035  # objects/bottle_cap.py: CEILING_GAP + CAP_TOP
ARM_LINKS_OVER_TABLE = ("panda_link3", "panda_link4", "panda_link5", "panda_link6")  # link7 sits at the TCP's height
LINK_TABLE_CLEARANCE_M = 0.1  # their origins this far above the table (the wrist's links are ~8 cm across)
PAD_HALF_HEIGHT_M = 0.01
SET_DOWN_EXTRA_M = 0.005  # set-down goal below the table contact: blocked there, then held
SEARCH_BACKOFF_M = 0.003  # a blocked probe backs up this far before the next
YAWS_DEG = (0, 30, -30, 60, -60, 90, -90, 120, -120, 150, -150, 180)


# --- geometry -------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Upright:
    """A body of revolution standing near upright: its axis (unit, up), the axis point at its top (the
    bottle's rim, the cap's top face), its lowest height, and radius by height ((z, r) rows, world z)."""

    top: np.ndarray
    axis: np.ndarray
    bottom_z: float
    profile: np.ndarray
    rotation: np.ndarray | None = None  # the piece frame's, where known (truth); else the turn is arbitrary

    def frame(self) -> np.ndarray:
        """A frame at `top` with z along the axis."""
        X = np.eye(4)
        X[:3, :3] = _frame_with_z(self.axis) if self.rotation is None else self.rotation
        X[:3, 3] = self.top
        return X

    def point_at(self, z: float) -> np.ndarray:
        """The axis point at world height z."""
        return self.top + self.axis * (z - self.top[2]) / self.axis[2]


def fit_circle(xy: np.ndarray) -> tuple[np.ndarray, float]:
    """Least-squares circle through 2-D points (Kasa): centre, radius. Works on a partial arc."""
    A = np.c_[2 * xy, np.ones(len(xy))]
    b = (xy ** 2).sum(1)
    sol, *_ = np.linalg.lstsq(A, b, rcond=None)
    centre = sol[:2]
    return centre, float(np.sqrt(max(sol[2] + centre @ centre, 0.0)))


def _frame_with_z(z: np.ndarray) -> np.ndarray:
    z = z / np.linalg.norm(z)
    x = np.cross([0.0, 1.0, 0.0], z) if abs(z[1]) < 0.9 else np.cross(z, [1.0, 0.0, 0.0])
    x /= np.linalg.norm(x)
    return np.c_[x, np.cross(z, x), z]


def _turn_z(angle: float) -> np.ndarray:
    X = np.eye(4)
    c, s = np.cos(angle), np.sin(angle)
    X[:2, :2] = [[c, -s], [s, c]]
    return X


def bottle_from_cloud(points: np.ndarray, slice_m: float = 0.006, min_points: int = 12) -> Upright:
    """The bottle's axis from circle fits of horizontal slices of its (partial) cloud: a line through the
    slice centres of the body weighted by their point counts; the rim at the cloud's top on that line."""
    z_low, z_top = float(points[:, 2].min()), float(points[:, 2].max())
    rows = []
    for z0 in np.arange(z_low + slice_m, z_top - 0.5 * slice_m, slice_m):
        inside = points[(points[:, 2] >= z0) & (points[:, 2] < z0 + slice_m)]
        if len(inside) >= min_points:
            centre, radius = fit_circle(inside[:, :2])
            rows.append((z0 + 0.5 * slice_m, *centre, radius, len(inside)))
    if len(rows) < 3:
        raise PlanningError(f"the bottle's cloud has too few slices for an axis ({len(rows)} of >= 3)")
    table = np.array(rows)
    z, centres, radii, weights = table[:, 0], table[:, 1:3], table[:, 3], table[:, 4]
    # centre(z) = c0 + k z: the axis, by weighted least squares (a bottle stands within a few degrees)
    A = np.c_[np.ones_like(z), z] * np.sqrt(weights)[:, None]
    coef, *_ = np.linalg.lstsq(A, centres * np.sqrt(weights)[:, None], rcond=None)
    axis = np.array([coef[1, 0], coef[1, 1], 1.0])
    axis /= np.linalg.norm(axis)
    top = np.array([coef[0, 0] + coef[1, 0] * z_top, coef[0, 1] + coef[1, 1] * z_top, z_top])
    return Upright(top, axis, z_low, np.c_[z, radii])


def cap_from_cloud(points: np.ndarray, table_z: float, disc_m: float = 0.002) -> Upright:
    """The cap stands on its open end: its top disc (all of it faces the overhead camera) gives the axis
    point and radius; the axis is vertical; its height reaches down to the table."""
    z_top = float(points[:, 2].max())
    disc = points[points[:, 2] > z_top - disc_m]
    if len(disc) < 8:
        raise PlanningError(f"the cap's top face shows only {len(disc)} points")
    centre = 0.5 * (disc[:, :2].min(0) + disc[:, :2].max(0))  # the mean leans towards the side seen below the rim
    radius = float(np.linalg.norm(disc[:, :2] - centre, axis=1).max())
    return Upright(np.r_[centre, z_top], np.array([0.0, 0.0, 1.0]), table_z, np.array([[0.5 * (z_top + table_z), radius]]))


def upright_from_truth(X_WP: np.ndarray, vertices: np.ndarray, slice_m: float = 0.006) -> Upright:
    """The same description from a piece's true pose and its mesh (object frame: z is the axis)."""
    local_top = float(vertices[:, 2].max())
    radial = np.hypot(vertices[:, 0], vertices[:, 1])
    rows = []
    for z0 in np.arange(vertices[:, 2].min(), local_top, slice_m):
        inside = (vertices[:, 2] >= z0) & (vertices[:, 2] < z0 + slice_m)
        if inside.any():
            rows.append(((X_WP @ [0, 0, z0 + 0.5 * slice_m, 1.0])[2], float(radial[inside].max())))
    world = vertices @ X_WP[:3, :3].T + X_WP[:3, 3]
    return Upright((X_WP @ [0.0, 0.0, local_top, 1.0])[:3], X_WP[:3, 2].copy(), float(world[:, 2].min()),
                   np.array(rows), X_WP[:3, :3].copy())


def seating_error(X_bottle: np.ndarray, X_cap: np.ndarray, top_local_z: float) -> tuple[float, float, float]:
    """How far a cap is from seated on its bottle, both frames the unbroken object's: (axial offset of the
    cap along the bottle's axis, m, positive = too high; radial offset at the cap's top, m; tilt between
    the axes, deg). The turn about the axis does not count: the cap is symmetric."""
    top_cap = (X_cap @ [0.0, 0.0, top_local_z, 1.0])[:3]
    top_seated = (X_bottle @ [0.0, 0.0, top_local_z, 1.0])[:3]
    axis = X_bottle[:3, 2]
    d = top_cap - top_seated
    axial = float(d @ axis)
    radial = float(np.linalg.norm(d - axial * axis))
    tilt = float(np.degrees(np.arccos(np.clip(X_cap[:3, 2] @ axis, -1.0, 1.0))))
    return axial, radial, tilt


# --- the skill ------------------------------------------------------------------------------------------
class CapCloseParams(SkillParams):
    meet_xy: Annotated[list[float], Field(min_length=2, max_length=2)] = [0.0, 0.0]
    bottle_lift_m: Annotated[float, Field(ge=0.0, le=0.2)] = 0.03
    set_down: bool = True  # stand the carried bottle back on the table (keep holding it) for the insertion
    carry_speed: Annotated[float, Field(gt=0.0, le=1.0)] = 0.3
    bottle_grasp_height: Annotated[float, Field(gt=0.1, lt=0.9)] = 0.45  # of the bottle's height, preferred
    bottle_min_grasp_z_m: Annotated[float, Field(ge=0.02, le=0.3)] = 0.05  # above the table (palm clearance)
    max_grasp_radius_m: Annotated[float, Field(gt=0.01, le=0.04)] = 0.036
    max_taper_m: Annotated[float, Field(gt=0.0, le=0.02)] = 0.002  # radius change along the pads
    neck_keepout_m: Annotated[float, Field(ge=0.0, le=0.2)] = 0.05  # grasp at least this far below the rim
    cap_grip_below_top_m: Annotated[float, Field(ge=0.0, le=0.03)] = 0.008
    pregrasp_m: Annotated[float, Field(ge=0.03, le=0.3)] = 0.10
    grasp_force_n: Annotated[float, Field(gt=0.0, le=panda.GRIPPER_FORCE_MAX)] = 60.0
    cap_grasp_force_n: Annotated[float, Field(gt=0.0, le=panda.GRIPPER_FORCE_MAX)] = 40.0
    min_finger_gap_m: Annotated[float, Field(ge=0.0, le=0.05)] = 0.005
    hover_m: Annotated[float, Field(ge=0.02, le=0.4)] = 0.10  # cap wait height above the rim
    approach_m: Annotated[float, Field(ge=0.005, le=0.1)] = 0.025  # the cap starts this far above seated
    insert_speed_mps: Annotated[float, Field(gt=0.0, le=0.05)] = 0.01
    overshoot_m: Annotated[float, Field(ge=0.0, le=0.01)] = 0.003  # the planned depth beyond seated
    contact_torque_nm: Annotated[float, Field(gt=0.0, le=20.0)] = 1.5
    contact_lag_m: Annotated[float, Field(gt=0.0, le=0.02)] = 0.002
    seated_tol_m: Annotated[float, Field(gt=0.0, le=0.02)] = 0.004  # blocked this close to seated = seated
    search_step_m: Annotated[float, Field(ge=0.0, le=0.005)] = 0.0008  # spiral pitch; 0 = no search
    search_probes: Annotated[int, Field(ge=0, le=60)] = 24
    press_m: Annotated[float, Field(ge=0.0, le=0.01)] = 0.002  # push the released cap this far past contact
    speed: Annotated[float, Field(gt=0.0, le=1.0)] = 0.5
    approach_speed: Annotated[float, Field(gt=0.0, le=1.0)] = 0.2
    settle_s: Annotated[float, Field(ge=0.0, le=2.0)] = 0.3


class CapCloseSkill(Skill):
    """Shared execution; subclasses say how the bottle and the cap are measured."""

    skill = "cap_close"
    impl: ClassVar[str] = ""
    Params = CapCloseParams

    # -- measurement (per implementation) ---------------------------------------------------------------
    def pieces(self) -> tuple[str, str]:
        """(bottle, cap) piece names: the asset's convention (piece_0 the bottle) when it is known."""
        asset = self.ctx.blackboard.get("asset")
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
        held: dict[str, np.ndarray] = ctx.blackboard.setdefault(HELD_KEY, {})
        ctx.blackboard[PARTS_KEY] = {roles["bottle"]: bottle, roles["cap"]: cap}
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
        if ROLES_KEY in ctx.blackboard:
            return ctx.blackboard[ROLES_KEY]
        where = self.measure(bottle, "bottle").top[:2]
        distance = {a.name: float(np.linalg.norm(np.asarray(a.base.xyz[:2]) - where)) for a in ctx.cfg.arms}
        near = min(distance, key=distance.get)
        roles = {"bottle": near, "cap": next(a for a in ctx.arms if a != near)}
        ctx.blackboard[ROLES_KEY] = roles
        return roles

    # -- phase 1: the picks -----------------------------------------------------------------------------
    def _bottle_grasps(self, arm: str, shape: Upright) -> list[np.ndarray]:
        """Side grasps on the body: approach horizontal, fingers closing across the axis; first the approach
        from the arm's base, then turned about the bottle's axis by up to 90 deg each way, each also with
        the hand flipped about its approach."""
        p, table = self.params, self.ctx.cfg.scene.table.top_z
        height = shape.top[2] - table
        z, r = shape.profile[:, 0], shape.profile[:, 1]
        # where the pads (~2 cm tall) squeeze a straight wall: a taper would push the bottle round the grip
        straight = np.array([np.ptp(r[np.abs(z - zi) <= PAD_HALF_HEIGHT_M]) <= p.max_taper_m for zi in z])
        z_ok = (r <= p.max_grasp_radius_m) & (z >= table + p.bottle_min_grasp_z_m) \
            & (z <= shape.top[2] - p.neck_keepout_m) & straight
        if not z_ok.any():
            raise PlanningError(f"no straight part of the bottle's body narrower than max_grasp_radius_m "
                                f"{p.max_grasp_radius_m * 1000:.0f} mm between the table clearance and the neck")
        candidates = z[z_ok]
        z = float(candidates[np.argmin(np.abs(candidates - (table + p.bottle_grasp_height * height)))])
        centre = shape.point_at(z)
        base = np.asarray(self.ctx.cfg.arm(arm).base.xyz, dtype=float)
        towards = np.arctan2(*(centre[:2] - base[:2])[::-1])
        out = []
        for turn in np.radians((0, 30, -30, 60, -60, 90, -90)):
            approach = np.array([np.cos(towards + turn), np.sin(towards + turn), 0.0])
            fingers = np.cross([0.0, 0.0, 1.0], approach)
            for flip in (1.0, -1.0):
                X = np.eye(4)
                X[:3, :3] = np.c_[flip * np.cross(fingers, approach), flip * fingers, approach]
                X[:3, 3] = centre
                out.append(X)
        return out

    def _cap_grasp(self, shape: Upright) -> list[np.ndarray]:
        """Top-down grasps at the cap's centre, every 30 deg of turn, fingertips above the table."""
        p, table = self.params, self.ctx.cfg.scene.table.top_z
        z = max(shape.top[2] - p.cap_grip_below_top_m, table + FINGERTIP_BELOW_TCP_M + 0.002)
        out = []
        for yaw in np.radians(YAWS_DEG):
            X = np.eye(4)
            X[:3, :3] = _turn_z(yaw)[:3, :3] @ np.diag([1.0, -1.0, -1.0])
            X[:3, 3] = np.r_[shape.top[:2], z]
            out.append(X)
        return out

    def _pick(self, roles: dict[str, str], parts: dict[str, str], held: dict[str, np.ndarray]) -> Generator[None, None, str]:
        ctx, p = self.ctx, self.params
        todo = [role for role in ("bottle", "cap") if role not in held]
        plans: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, Upright]] = {}
        try:
            for role in todo:
                arm = roles[role]
                shape = self.measure(parts[role], role)
                options = self._bottle_grasps(arm, shape) if role == "bottle" else self._cap_grasp(shape)
                for X in options:
                    pre = X.copy()
                    pre[:3, 3] -= p.pregrasp_m * X[:3, 2]
                    via = pre.copy()
                    via[2, 3] = max(pre[2, 3], shape.top[2] + 0.08)
                    q_via = self._ik_clear(arm, via, None)
                    q_pre = None if q_via is None else self._ik_clear(arm, pre, q_via)
                    q_grasp = None if q_pre is None else self._ik_clear(arm, X, q_pre)
                    if q_grasp is not None and (role == "cap" or self._carried(arm, X, shape, q_grasp) is not None):
                        plans[role] = (X, q_via, q_pre, q_grasp, shape)
                        break
                else:
                    return f"no reachable {role} grasp for {arm} ({len(options)} tried)"
        except PlanningError as exc:
            return f"planning the grasps: {exc}"
        arms = {roles[r]: r for r in todo}
        ctx.log("cap_close: grasps " + ", ".join(f"{roles[r]} {r} at {np.round(plans[r][0][:3, 3], 3).tolist()}" for r in todo))
        yield from ctx.gripper({arm: (panda.GRIPPER_WIDTH_MAX, None) for arm in arms})
        for index in (1, 2):  # above the pre-grasp, then the pre-grasp
            if not (yield from move_or_block(ctx, {roles[r]: plans[r][index] for r in todo}, p.speed)):
                return "an arm was held back on its way to the pre-grasp"
        ctx.log("cap_close: at the pre-grasps")
        if not (yield from move_or_block(ctx, {roles[r]: plans[r][3] for r in todo}, p.approach_speed)):
            ctx.log("cap_close: an approach was blocked before its grasp pose; closing there", "WARN")
        for r in todo:
            ctx.controller.set_gripper(roles[r], 0.0, p.grasp_force_n if r == "bottle" else p.cap_grasp_force_n)
        t0 = ctx.time()  # done when the fingers stop (as skills.pick.close_gripper; the forces differ per arm)
        yield from ctx.wait(1.0, until=lambda: ctx.time() > t0 + 0.15 and
                            all(abs(ctx.state(a).gripper_speed) < 5e-3 for a in arms))
        tcp = {r: ctx.tcp_pose(roles[r]) for r in todo}
        goals = {}
        for r in todo:
            lifted = tcp[r].copy()
            lifted[2, 3] += p.bottle_lift_m if r == "bottle" else 0.06
            q = solve_ik_within_limits(ctx, roles[r], lifted, ctx.state(roles[r]).q)
            if q is None:
                return f"no IK solution to lift the {r}"
            goals[roles[r]] = q
        yield from move_or_block(ctx, goals, p.approach_speed)
        ctx.log("cap_close: lifted")
        problems = []
        for r in todo:
            width = ctx.state(roles[r]).gripper_width
            if width < p.min_finger_gap_m:
                ctx.controller.set_gripper(roles[r], panda.GRIPPER_WIDTH_MAX)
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
        """The joint goal that carries the bottle grasped at X_WG (lifted, its rim over meet_xy), if any."""
        p = self.params
        goal = X_WG.copy()
        goal[:3, 3] += np.r_[np.asarray(p.meet_xy) - shape.top[:2], p.bottle_lift_m]
        return self._ik_clear(arm, goal, seed)

    def _ik_clear(self, arm: str, X: np.ndarray, seed: np.ndarray | None) -> np.ndarray | None:
        """IK within the limits whose wrist and forearm stay clear of the table (low side grasps can put
        the elbow or wrist into it; the kinematics know no obstacles)."""
        q = solve_ik_within_limits(self.ctx, arm, X, seed)
        if q is None:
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
        if not (yield from move_or_block(ctx, {b_arm: q_b, c_arm: wait[1]}, p.carry_speed)):
            return "an arm was held back on its way to the meeting point"
        if p.set_down:  # back on the table, still held: the table carries the push of the insertion
            down = bottle_goal.copy()
            down[2, 3] -= p.bottle_lift_m + SET_DOWN_EXTRA_M
            q_down = self._ik_clear(b_arm, down, q_b)
            if q_down is None:
                return "no IK solution to set the bottle down at meet_xy"
            yield from move_or_block(ctx, {b_arm: q_down}, p.approach_speed)
            ctx.controller.move_to(b_arm, ctx.state(b_arm).q, 0.5)  # stand, do not press
        ctx.log("cap_close: bottle at the meeting point, cap above it")
        yield from ctx.wait(p.settle_s)
        return ""

    def _cap_goal(self, arm: str, neck: Upright, X_GK: np.ndarray, height: float,
                  seed: np.ndarray | None = None, precise: bool = False) -> tuple[np.ndarray, np.ndarray] | None:
        """(X_WG, q) that put the cap's top `height` above its seated place on `neck`, its axis along the
        neck's; the first turn about the axis with an IK solution (the bottle's own turn first, where known)."""
        seated = neck.frame()
        seated[:3, 3] = neck.top + neck.axis * (SEATED_TOP_ABOVE_RIM_M + height)
        for yaw in np.radians(YAWS_DEG):
            X_WG = seated @ _turn_z(yaw) @ inverse(X_GK)
            q = self._ik(arm, X_WG, seed, precise)
            if q is not None:
                return X_WG, q
        return None

    def _ik(self, arm: str, X: np.ndarray, seed: np.ndarray | None, precise: bool) -> np.ndarray | None:
        if not precise:
            return solve_ik_within_limits(self.ctx, arm, X, seed)
        ctx = self.ctx
        q = ctx.kinematics.solve_ik(arm, X, ctx.state(arm).q if seed is None else seed, 1e-4, np.radians(0.2))
        limits = ctx.cfg.limits
        if q is None or np.any(q < limits.q_min()) or np.any(q > limits.q_max()):
            return None
        return q

    # -- phase 3: insertion -----------------------------------------------------------------------------
    def _insert(self, arm: str, neck: Upright, X_GK_at_grasp: np.ndarray) -> Generator[None, None, Result]:
        ctx, p = self.ctx, self.params
        X_GK = self.measure_in_hand("cap", arm, X_GK_at_grasp)
        above = self._cap_goal(arm, neck, X_GK, p.approach_m, precise=True)
        if above is None:
            return Result.fail(f"no IK solution for {arm} with the cap {p.approach_m} m above the neck")
        X_above, q_above = above
        if not (yield from move_or_block(ctx, {arm: q_above}, p.speed)):
            return Result.fail(f"{arm} was held back on its way above the neck")
        yield from ctx.wait(p.settle_s)
        # correct the tracking error the encoders show (the controller's steady-state offset)
        X_GK = self.measure_in_hand("cap", arm, X_GK_at_grasp)
        above = self._cap_goal(arm, neck, X_GK, p.approach_m, q_above, precise=True)
        X_above = above[0] if above else X_above
        offset = X_above[:3, 3] - ctx.tcp_pose(arm)[:3, 3]
        ctx.log(f"cap_close: tracking error above the neck {np.round(offset * 1000, 2).tolist()} mm")
        base = X_above.copy()
        base[:3, 3] += offset
        axis = neck.axis
        descended, height_left = 0.0, p.approach_m
        for probe in range(p.search_probes + 1):
            lateral = _spiral(probe, p.search_step_m, axis)
            start, end = base.copy(), base.copy()
            start[:3, 3] += lateral - axis * descended
            end[:3, 3] += lateral - axis * (p.approach_m + p.overshoot_m)
            depth = descended + (yield from self._descend(arm, start, end))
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
        yield from self._release_and_press(arm, axis)
        return self.verdict(arm, neck)

    def _descend(self, arm: str, start: np.ndarray, end: np.ndarray) -> Generator[None, None, float]:
        """Go to `start`, then stream the TCP towards `end` at insert_speed_mps until contact; how far it
        went (m, along the line, measured at the encoders)."""
        ctx, p = self.ctx, self.params
        q0 = self._ik(arm, start, ctx.state(arm).q, True)
        if q0 is not None:
            yield from move_or_block(ctx, {arm: q0}, p.approach_speed)
        line = end[:3, 3] - start[:3, 3]
        length = float(np.linalg.norm(line))
        direction = line / length
        tau = self._tau(arm)
        for _ in range(50):
            tau = 0.95 * tau + 0.05 * self._tau(arm)
            yield
        tau0, t0, seed = tau, ctx.time(), ctx.state(arm).q
        replan_s, next_at = 0.02, t0
        origin = ctx.tcp_pose(arm)[:3, 3]
        commanded = 0.0
        while True:
            now = ctx.time()
            tau = 0.95 * tau + 0.05 * self._tau(arm)
            went = float((ctx.tcp_pose(arm)[:3, 3] - origin) @ direction)
            felt = float(np.max(np.abs(tau - tau0)))
            if felt > p.contact_torque_nm or commanded - went > p.contact_lag_m:
                break
            if went >= length - 5e-4 or now - t0 > length / p.insert_speed_mps + 2.0:
                break
            if now >= next_at:
                commanded = min(length, (now - t0 + 2 * replan_s) * p.insert_speed_mps)
                X = start.copy()
                X[:3, 3] += direction * commanded
                q = self._ik(arm, X, seed, True)
                if q is not None:
                    ctx.controller.move_to(arm, q, 1.0)
                    seed = q
                next_at = now + replan_s
            yield
        ctx.controller.move_to(arm, ctx.state(arm).q, 0.5)  # compliant: stop pushing
        yield from ctx.wait(0.1)
        return float((ctx.tcp_pose(arm)[:3, 3] - origin) @ direction)

    def _release_and_press(self, arm: str, axis: np.ndarray) -> Generator[None, None, None]:
        ctx, p = self.ctx, self.params
        ctx.controller.set_gripper(arm, panda.GRIPPER_WIDTH_MAX)
        ctx.blackboard[HELD_KEY].pop("cap", None)  # released: a retry picks it up again
        yield from ctx.wait(2.0, until=lambda: ctx.state(arm).gripper_width > panda.GRIPPER_WIDTH_MAX - 0.002)
        X = ctx.tcp_pose(arm)
        up = X.copy()
        up[:3, 3] += axis * 0.04
        q = self._ik(arm, up, ctx.state(arm).q, False)
        if q is not None:
            yield from move_or_block(ctx, {arm: q}, p.approach_speed)
        if p.press_m > 0.0:
            ctx.controller.set_gripper(arm, 0.0)
            yield from ctx.wait(2.0, until=lambda: ctx.state(arm).gripper_width < 0.002)
            # the closed fingertips FINGERTIP_BELOW_TCP_M below the TCP; the cap's top near the old TCP + grip depth
            press = X.copy()
            press[:3, 3] += axis * (FINGERTIP_BELOW_TCP_M + p.cap_grip_below_top_m)
            end = press.copy()
            end[:3, 3] -= axis * (0.01 + p.press_m)
            start = press.copy()
            start[:3, 3] += axis * 0.01
            yield from self._descend(arm, start, end)
            q = self._ik(arm, up, ctx.state(arm).q, False)
            if q is not None:
                yield from move_or_block(ctx, {arm: q}, p.approach_speed)
        yield from ctx.wait(p.settle_s)

    def verdict(self, arm: str, neck: Upright) -> Result:
        """Whether the cap is seated, by this implementation's own measurement."""
        raise NotImplementedError

    def _tau(self, arm: str) -> np.ndarray:
        tau = self.ctx.state(arm).tau_ext
        return np.zeros(7) if tau is None else np.asarray(tau, dtype=float)


def _spiral(k: int, pitch: float, axis: np.ndarray) -> np.ndarray:
    """The k-th probe of an Archimedean spiral (points ~one pitch apart) in the plane normal to `axis`."""
    if k == 0 or pitch == 0.0:
        return np.zeros(3)
    angle = np.sqrt(4 * np.pi * k)
    radius = pitch * angle / (2 * np.pi)
    R = _frame_with_z(axis)
    return R @ np.array([radius * np.cos(angle), radius * np.sin(angle), 0.0])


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
            seen = cap_from_cloud(self._observe().parts[cap].points, neck.bottom_z)
        except (PlanningError, KeyError) as exc:
            return Result.fail(f"checking the cap: {exc}")
        axial = float((seen.top - neck.top) @ neck.axis) - SEATED_TOP_ABOVE_RIM_M
        radial = float(np.linalg.norm(seen.top[:2] - neck.top[:2]))
        text = f"cap top {axial * 1000:+.1f} mm from seated, {radial * 1000:.1f} mm off the neck axis (camera)"
        if abs(axial) <= self.params.seated_tol_m and radial <= 0.005:
            return Result.ok(f"capped: {text}")
        return Result.fail(f"not seated: {text}")


class OracleCapClose(CapCloseSkill):
    impl = "oracle"

    def _truth(self):
        if self.ctx.truth is None or self.ctx.blackboard.get("asset") is None:
            raise PlanningError("the oracle needs the simulator's ground truth and the scene's asset")
        return self.ctx.truth, self.ctx.blackboard["asset"]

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
        if abs(axial) <= self.params.seated_tol_m and radial <= 0.002 and tilt <= 5.0:
            return Result.ok(f"capped: {text}")
        return Result.fail(f"not seated: {text}")
