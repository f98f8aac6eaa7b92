"""Which grasp each empty hand tries next: the next untried candidate of the plan that the arm reaches
(hover, pre-grasp and grasp poses within the joint limits), from which both arms can reach an alignment
pose and the assembled pose (skills/align/reach.py), and that leaves room once the pieces are assembled,
for the other hands and for the other pieces."""
from __future__ import annotations

from dataclasses import replace
import numpy as np

from models.plan import AssemblyPlan, GraspPose
from skills.align.reach import (CLEAR, CLEAR_AT_GAP, CLEAR_AT_GAP_WIDE, CLEAR_WIDE, FITS, MEETS, UNREACHABLE,
                                alignment_fit, finger_half, fingers_on_pieces)
from skills.context import SkillContext
from skills.geometry import inverse, translated
from skills.hand import HAND_CLEARANCE_M, assembly_sweep, clear_once_assembled
from skills.motion import solve_ik_within_limits
from skills.pick.params import PickParams

# arm -> (grasp, q_pre, q_grasp, q_hover)
Choice = dict[str, tuple[GraspPose, np.ndarray, np.ndarray, np.ndarray]]


def choose_grasps(ctx: SkillContext, params: PickParams, active: list[str], plan: AssemblyPlan,
                  held: dict[str, np.ndarray], poses: dict[str, np.ndarray]) -> Choice | str:
    """For each active arm, the next untried candidate with IK solutions for its hover, pre-grasp and
    grasp poses, such that both arms reach an alignment pose with these grasps with nothing meeting there
    (the first `params.alignment_checks` sets only: each check is an IK search) and all hands (these and
    the `held` ones: arm -> TCP pose) clear each other once assembled; failing that, the best such set:
    by how well it aligns (skills/align/reach.FITS: clear with room to spare, clear, clear at the gap
    only, something meeting at the gap, not reached), then by whether the hands clear once assembled.
    Marks the candidates tried in `ctx.task.tried_grasps`; returns what is wrong if an arm has none
    left. `poses`: where the pieces' model frames lie (empty: every grasp counts as clearing)."""
    tried = {arm: ctx.task.tried_grasps.setdefault(arm, []) for arm in active}
    options = {arm: [(i, g) for i, planned in enumerate(plan.candidates.get(arm) or [plan.grasps[arm]])
                     if i not in tried[arm] for g in (planned, flipped(planned))]  # x and -x grasp alike
               for arm in active}
    reach: dict[tuple[str, int], tuple | None] = {}

    def reachable(arm: str, k: int):
        if (arm, k) not in reach:
            reach[(arm, k)] = reach_grasp(ctx, params, arm, options[arm][k][1])
        return reach[(arm, k)]

    fits: dict[bytes, int] = {}  # hands (their TCP poses' bytes) -> how well they align (skills/align/reach.py)

    def fit(hands: dict[str, np.ndarray]) -> int:
        key = b"".join(hands[arm].tobytes() for arm in sorted(hands))
        if key not in fits:
            if len(fits) >= params.alignment_checks:
                return UNREACHABLE
            fits[key] = alignment(ctx, params, plan, hands, poses)
        return fits[key]

    def pick(arms: list[str], partners: dict[str, np.ndarray], must_clear: bool, least_fit: int) -> dict | None:
        if not arms:
            return {} if least_fit == UNREACHABLE or fit(partners) >= least_fit else None
        arm, rest = arms[0], arms[1:]
        for k, (_, grasp) in enumerate(options[arm]):
            if must_clear and not clears(ctx, arm, grasp, partners, poses):
                continue
            if (qs := reachable(arm, k)) is None:
                continue
            others = pick(rest, {**partners, arm: grasp.X_WG}, must_clear, least_fit)
            if others is not None:
                return {arm: (k, grasp, *qs), **others}
        return None

    found = next(filter(None, (pick(list(active), dict(held), clear, least_fit)
                               for least_fit in FITS for clear in (True, False))), None)
    for arm in active:  # tried: the chosen candidate, and those reachable neither way
        chosen_k = found[arm][0] if found else None
        for index in dict.fromkeys(i for i, _ in options[arm]):
            ks = [k for k, (i, _) in enumerate(options[arm]) if i == index]
            if chosen_k in ks or all(reach.get((arm, k), 0) is None for k in ks):
                tried[arm].append(index)
    if fits:
        counts = [sum(f in kinds for f in fits.values())
                  for kinds in ((CLEAR_WIDE, CLEAR), (CLEAR_AT_GAP_WIDE, CLEAR_AT_GAP), (MEETS,))]
        ctx.log(f"pick: of {len(fits)} grasp sets checked, {counts[0]} reach an alignment pose with all clear, "
                f"{counts[1]} one clear at the gap (something meets once assembled), {counts[2]} one with "
                "something meeting at the gap", "INFO" if counts[0] else "WARN")
    if found is None:
        empty = [arm for arm in active if not any(reachable(arm, k) for k in range(len(options[arm])))]
        return f"{', '.join(empty) or active[0]}: no reachable grasp candidate left"
    return {arm: (grasp, *qs) for arm, (_, grasp, *qs) in found.items()}


def alignment(ctx: SkillContext, params: PickParams, plan: AssemblyPlan, hands: dict[str, np.ndarray],
              poses: dict[str, np.ndarray]) -> int:
    """How well, with the hands at `hands` (arm -> TCP pose: planned grasps, held hands) on the pieces at
    `poses`, both arms reach an alignment pose and the assembled pose (`alignment_fit`; the best fit,
    CLEAR_WIDE, where a pose is unknown: every set counts as clearing)."""
    parts = ctx.task.parts
    if any(arm not in hands or parts.get(arm) not in poses for arm in ctx.arms):
        return CLEAR_WIDE
    in_hand = {arm: inverse(hands[arm]) @ poses[parts[arm]] for arm in ctx.arms}
    direction = plan.disassembly_dir / np.linalg.norm(plan.disassembly_dir)
    return alignment_fit(ctx, plan.alignment, direction, params.alignment_gap_m, in_hand,
                         params.alignment_clearance_m, fingers_on_pieces(ctx, in_hand))


def clears(ctx: SkillContext, arm: str, grasp: GraspPose, partners: dict[str, np.ndarray],
           poses: dict[str, np.ndarray]) -> bool:
    """Whether `grasp` leaves room once the pieces are assembled: for the other hands (`partners`: arm
    -> its TCP pose, planned or held) and for the other pieces (assembly drives them towards this
    hand). Hands and pieces expressed in the unbroken object's frame (each piece's frame is that
    frame, so this is where they will be once assembled) must not overlap; each hand's fingers closed
    on its piece, as they are then (open, the fingers of two hands holding small pieces side by side
    would overlap where the closed ones do not)."""
    parts, shape = ctx.task.parts, ctx.task.imaginary_points
    if grasp.part not in poses or any(parts[other] not in poses for other in partners):
        return True
    hand = inverse(poses[grasp.part]) @ grasp.X_WG
    others = {other: inverse(poses[parts[other]]) @ X_WG for other, X_WG in partners.items()}
    return clear_once_assembled(hand, [points for part, points in shape.items() if part != grasp.part],
                                list(others.values()), _assembly_sweep(ctx, arm), HAND_CLEARANCE_M,
                                finger_half(ctx, arm, inverse(hand)),
                                [finger_half(ctx, other, inverse(X)) for other, X in others.items()])


def _assembly_sweep(ctx: SkillContext, arm: str) -> np.ndarray:
    """`arm`'s hand offsets from where it ends assembled, relative to the other piece, on the way in
    (skills/hand.assembly_sweep; d: the plan's disassembly direction, in the object frame)."""
    plan = ctx.task.plan
    if plan is None:
        return np.zeros((1, 3))
    return assembly_sweep(plan.alignment[:3, :3].T @ plan.disassembly_dir, 1.0 if arm == ctx.arms[1] else -1.0)


def reach_grasp(ctx: SkillContext, params: PickParams, arm: str, grasp: GraspPose
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """(q_pre, q_grasp, q_hover) if the arm reaches the grasp's pre-grasp and grasp poses."""
    pre = translated(grasp.X_WG, -params.pregrasp_m * grasp.approach)
    q_pre = solve_ik_within_limits(ctx, arm, pre)
    q_grasp = None if q_pre is None else solve_ik_within_limits(ctx, arm, grasp.X_WG, q_pre)
    return None if q_grasp is None else (q_pre, q_grasp, _hover(ctx, params, arm, pre, q_pre))


def _hover(ctx: SkillContext, params: PickParams, arm: str, pre: np.ndarray, q_pre: np.ndarray) -> np.ndarray:
    """The via point above the pre-grasp (so the hand comes down onto the piece, not across the table):
    `hover_z_m` above the table, else half as high; the pre-grasp itself when neither is reachable (a
    side approach close to the arm's base)."""
    top = ctx.cfg.scene.table.top_z
    for height in (params.hover_z_m, params.hover_z_m / 2):
        hover = pre.copy()
        hover[2, 3] = max(pre[2, 3], top + height)
        q_hover = solve_ik_within_limits(ctx, arm, hover, q_pre)
        if q_hover is not None:
            return q_hover
    return q_pre


def flipped(grasp: GraspPose) -> GraspPose:
    """The same grasp with the hand turned half about its approach (the fingers close along the same line)."""
    X = grasp.X_WG.copy()
    X[:3, :2] = -X[:3, :2]
    return replace(grasp, X_WG=X)
