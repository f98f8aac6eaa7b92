"""Which grasp each empty hand tries next: the next untried candidate of the plan that the arm reaches
(hover, pre-grasp and grasp poses within the joint limits), from which both arms can reach an alignment
pose and the assembled pose (skills/align/reach.py), and that leaves room once the pieces are assembled,
for the other hands and for the other pieces."""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from models.plan import AssemblyPlan, GraspPose
from skills.align.carry import lowest_at
from skills.align.reach import (CLEAR, CLEAR_AT_GAP, CLEAR_AT_GAP_WIDE, CLEAR_WIDE, MEETS, UNREACHABLE,
                                alignment_fit, finger_half, fingers_on_pieces, goals_at)
from skills.context import SkillContext
from skills.geometry import inverse, rotation_about, translated
from skills.hand import HAND_CLEARANCE_M, HAND_ROOM_M, assembly_sweep, clear_once_assembled, hands_collide
from skills.motion import solve_ik_within_limits
from skills.pick.params import PickParams

# How far below the table's top an arm at a pre-grasp or grasp pose may reach (`into_table`): a centimetre
# of leeway for the fingertips of a grasp low on a piece, which the pads' compliance and the table share.
INTO_TABLE_M = 0.01
_NOTHING_HELD = np.zeros((0, 3))

# Where the table holds a piece, the other arm's grasps checked for reaching onto it: the set-down spot is
# chosen by them (skills/pick/rest.py), and the grasp afterwards among at least as many.
ONTO_CHECKS = 8
# ... and whether the arm still reaches onto it with its piece turned this far about the fingers' line either
# way: `align` has that one pose only, and a piece turns in a friction grasp on the lift (7-37 deg measured on
# the heuristic's set-downs of seeds 1 and 24), so a grasp that reaches it only as planned is put back.
ONTO_TURN_DEG = 10.0

# How a set's hands clear each other and the other pieces once assembled (`choose_grasps`): with room to
# spare between the hands (skills/hand.HAND_ROOM_M), by the clearance only; 0: they do not.
ROOMY, CLEARS = 2, 1

# arm -> (grasp, q_pre, q_grasp, q_hover)
Choice = dict[str, tuple[GraspPose, np.ndarray, np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class GraspChoice:
    grasps: Choice
    fit: int  # how the chosen set aligns (skills/align/reach.FITS); UNREACHABLE where it was not checked
    # arm -> whether any of its options clears the other pieces once assembled (False: whatever grasp it
    # takes, its hand runs into the other piece on the way in)
    clears_pieces: dict[str, bool]


def choose_grasps(ctx: SkillContext, params: PickParams, active: list[str], plan: AssemblyPlan,
                  held: dict[str, np.ndarray], poses: dict[str, np.ndarray]) -> GraspChoice | str:
    """For each active arm, an untried candidate with IK solutions for its hover, pre-grasp and grasp
    poses: the set that aligns best (skills/align/reach.FITS: both arms reach an alignment pose and the
    assembled pose with nothing meeting, with room to spare or with the clearance asked; nothing meeting
    at the gap only; something meeting at the gap; not reached), then whose hands (these and the `held`
    ones: arm -> TCP pose) clear each other once assembled (with room to spare, or by the clearance), then
    the earliest in `candidate_sets`' order. Only the first `params.alignment_checks` sets in that order are
    checked for alignment (an IK search each), those whose hands clear best first; the rest count as not
    reached. Where the table holds a piece, at least `ONTO_CHECKS` are checked, as many as the set-down
    spot was chosen by (skills/pick/rest.py), and before all else come the grasps from which the arm
    still reaches onto it with its piece turned in the grip (`reached_if_turned`).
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

    def hands(combo: tuple[int, ...]) -> dict[str, np.ndarray]:
        return {**held, **{arm: options[arm][k][1].X_WG for arm, k in zip(active, combo)}}

    room = Clearance(ctx, poses)
    parts = ctx.task.parts
    held_hands = {("held", arm): (arm, X, parts[arm]) for arm, X in held.items() if arm in parts}

    def clearing(combo: tuple[int, ...]) -> int:
        """How its hands clear: ROOMY, CLEARS or not at all (0)."""
        chosen = {(arm, k): (arm, options[arm][k][1].X_WG, options[arm][k][1].part) for arm, k in zip(active, combo)}
        hands = {**held_hands, **chosen}
        if not (all(room.of_pieces(key, *hand) for key, hand in chosen.items()) and room.of_each_other(hands)):
            return 0
        return ROOMY if room.of_each_other(hands, HAND_ROOM_M) else CLEARS

    def sets():
        """(combo, how its hands clear): those with room to spare first, then those that clear, then the
        rest, each group in `candidate_sets`' order, worked out only as far as the search below goes."""
        order = candidate_sets([len(options[arm]) for arm in active])
        cleared = {}
        for combo in order:
            cleared[combo] = clearing(combo)
            if cleared[combo] == ROOMY:
                yield combo, ROOMY
        for level in (CLEARS, 0):  # the first pass has judged them all by now
            yield from ((combo, level) for combo in order if cleared[combo] == level)

    fits: list[int] = []
    best: tuple[tuple[bool, int, int], tuple[int, ...]] | None = None
    checks = params.alignment_checks
    if ctx.task.resting and checks:  # one arm, one alignment pose (the piece on the table): a check costs
        checks = max(checks, ONTO_CHECKS)  # a fraction; as many as the set-down spot was chosen by
    for combo, clear in sets():
        if not all(reachable(arm, k) is not None for arm, k in zip(active, combo)):
            continue
        fit, firm = UNREACHABLE, False
        if len(fits) < checks:
            at = hands(combo)
            fit = alignment(ctx, params, plan, at, poses)
            firm = fit > UNREACHABLE and reached_if_turned(ctx, params, plan, at, poses)
            fits.append(fit)
        if best is None or (firm, fit, clear) > best[0]:
            best = ((firm, fit, clear), combo)
        if best[0] == (True, CLEAR_WIDE, ROOMY) or len(fits) >= checks:
            break  # nothing better to find: the best fit, or no checks left (later sets clear no better)
    found = None if best is None else dict(zip(active, best[1]))
    for arm in active:  # tried: the chosen candidate, and those reachable neither way
        chosen_k = found[arm] if found else None
        for index in dict.fromkeys(i for i, _ in options[arm]):
            ks = [k for k, (i, _) in enumerate(options[arm]) if i == index]
            if chosen_k in ks or all(reach.get((arm, k), 0) is None for k in ks):
                tried[arm].append(index)
    if fits:
        counts = [sum(f in kinds for f in fits)
                  for kinds in ((CLEAR_WIDE, CLEAR), (CLEAR_AT_GAP_WIDE, CLEAR_AT_GAP), (MEETS,))]
        ctx.log(f"pick: of {len(fits)} grasp sets checked, {counts[0]} reach an alignment pose with all clear, "
                f"{counts[1]} one clear at the gap (something meets once assembled), {counts[2]} one with "
                "something meeting at the gap", "INFO" if counts[0] else "WARN")
    if found is None:
        empty = [arm for arm in active if not any(reachable(arm, k) for k in range(len(options[arm])))]
        return f"{', '.join(empty) or active[0]}: no reachable grasp candidate left"
    clears = {arm: any(room.of_pieces((arm, k), arm, g.X_WG, g.part) for k, (_, g) in enumerate(options[arm]))
              for arm in active}
    return GraspChoice({arm: (options[arm][k][1], *reachable(arm, k)) for arm, k in found.items()},
                       best[0][1], clears)


def candidate_sets(counts: list[int]) -> list[tuple[int, ...]]:
    """Every combination of one option per arm (`counts`: how many each has; options come in pairs, a
    candidate and its flip), in the order their checks are spent on: by the candidates' ranks summed, a
    flip counting as two ranks more; among equals, fewer flips, then the more even ranks first. So the
    first few sets try different grasps for both arms, not the first grasp of one arm with every grasp
    of the other."""
    combos = np.array(np.meshgrid(*[np.arange(n) for n in counts], indexing="ij")).reshape(len(counts), -1).T
    rank = combos // 2 + 2 * (combos % 2)
    order = np.lexsort((*combos.T[::-1], rank.max(axis=1), (combos % 2).sum(axis=1), rank.sum(axis=1)))
    return [tuple(int(k) for k in combos[i]) for i in order]


def held_from_table(ctx: SkillContext, hands: dict[str, np.ndarray], poses: dict[str, np.ndarray]
                    ) -> dict[str, np.ndarray] | None:
    """arm -> X_G_P for each moving arm: its piece, lying at `poses`, held by its hand at `hands` (arm -> TCP
    pose); None where a hand or a piece's pose (the one on the table included) is unknown."""
    parts = ctx.task.parts
    moving = ctx.task.moving(ctx.arms)
    if any(arm not in hands or parts.get(arm) not in poses for arm in moving) or \
            any(part not in poses for part in ctx.task.resting.values()):
        return None
    return {arm: inverse(hands[arm]) @ poses[parts[arm]] for arm in moving}


def alignment(ctx: SkillContext, params: PickParams, plan: AssemblyPlan, hands: dict[str, np.ndarray],
              poses: dict[str, np.ndarray]) -> int:
    """How well, with the hands at `hands` (arm -> TCP pose: planned grasps, held hands) on the pieces at
    `poses`, both arms reach an alignment pose and the assembled pose (`alignment_fit`; the best fit,
    CLEAR_WIDE, where a pose is unknown: every set counts as clearing)."""
    if (in_hand := held_from_table(ctx, hands, poses)) is None:
        return CLEAR_WIDE
    direction = plan.disassembly_dir / np.linalg.norm(plan.disassembly_dir)
    return alignment_fit(ctx, plan.alignment, direction, params.alignment_gap_m, in_hand,
                         params.alignment_clearance_m, fingers_on_pieces(ctx, in_hand))


def reached_if_turned(ctx: SkillContext, params: PickParams, plan: AssemblyPlan, hands: dict[str, np.ndarray],
                      poses: dict[str, np.ndarray], turn_deg: float = ONTO_TURN_DEG) -> bool:
    """Where the table holds a piece: whether the moving arm, its hand at `hands`, still reaches the pose
    above the piece on the table (the one `align` goes to; IK only) with its piece turned `turn_deg` about
    the fingers' line (the TCP's y axis) either way. True where no piece rests or a pose is unknown."""
    if not ctx.task.resting or (in_hand := held_from_table(ctx, hands, poses)) is None:
        return True
    direction = plan.disassembly_dir / np.linalg.norm(plan.disassembly_dir)
    for sign in (1.0, -1.0):
        turn = np.eye(4)
        turn[:3, :3] = rotation_about(np.array([0.0, 1.0, 0.0]), np.radians(sign * turn_deg))
        turned = {arm: turn @ X_GP for arm, X_GP in in_hand.items()}
        if goals_at(ctx, plan.alignment, direction, params.alignment_gap_m, turned) is None:
            return False
    return True


class Clearance:
    """Whether grasps leave room once the pieces are assembled: for the other hands and for the other
    pieces (assembly drives them towards this hand). Hands and pieces expressed in the unbroken object's
    frame (each piece's frame is that frame, so this is where they will be once assembled) must not
    overlap; each hand's fingers closed on its piece, as they are then (open, the fingers of two hands
    holding small pieces side by side would overlap where the closed ones do not). A hand is named by a
    key (an option of an arm, a held hand); its placement and its check against the other pieces are
    made once per key."""

    def __init__(self, ctx: SkillContext, poses: dict[str, np.ndarray]) -> None:
        self.ctx, self.poses = ctx, poses
        self._placed: dict[object, tuple[np.ndarray, float] | None] = {}
        self._alone: dict[object, bool] = {}

    def placed(self, key: object, arm: str, X_WG: np.ndarray, part: str) -> tuple[np.ndarray, float] | None:
        """(TCP pose in the object frame, where its fingers stop), None where the piece's pose is unknown."""
        if key not in self._placed:
            self._placed[key] = None
            if part in self.poses:
                hand = inverse(self.poses[part]) @ X_WG
                self._placed[key] = (hand, finger_half(self.ctx, arm, inverse(hand)))
        return self._placed[key]

    def of_pieces(self, key: object, arm: str, X_WG: np.ndarray, part: str) -> bool:
        """The hand clears the other pieces all along the way in."""
        if key not in self._alone:
            placed = self.placed(key, arm, X_WG, part)
            shape = self.ctx.task.imaginary_points
            self._alone[key] = placed is None or clear_once_assembled(
                placed[0], [points for name, points in shape.items() if name != part], [],
                _assembly_sweep(self.ctx, arm), HAND_CLEARANCE_M, placed[1])
        return self._alone[key]

    def of_each_other(self, hands: dict[object, tuple[str, np.ndarray, str]], margin: float = HAND_CLEARANCE_M
                      ) -> bool:
        """The hands (key -> (arm, TCP pose in the world, its piece)) clear each other by `margin` once
        assembled."""
        known = [p for p in (self.placed(key, *hand) for key, hand in hands.items()) if p is not None]
        return not any(hands_collide(a[0], b[0], margin, (a[1], b[1]))
                       for i, a in enumerate(known) for b in known[i + 1:])


def _assembly_sweep(ctx: SkillContext, arm: str) -> np.ndarray:
    """`arm`'s hand offsets from where it ends assembled, relative to the other piece, on the way in
    (skills/hand.assembly_sweep; d: the plan's disassembly direction, in the object frame)."""
    plan = ctx.task.plan
    if plan is None:
        return np.zeros((1, 3))
    return assembly_sweep(plan.alignment[:3, :3].T @ plan.disassembly_dir, 1.0 if arm == ctx.arms[1] else -1.0)


def reach_grasp(ctx: SkillContext, params: PickParams, arm: str, grasp: GraspPose
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """(q_pre, q_grasp, q_hover) if the arm reaches the grasp's pre-grasp and grasp poses, with neither
    taking the arm or its hand into the table (`into_table`)."""
    pre = translated(grasp.X_WG, -params.pregrasp_m * grasp.approach)
    q_pre = solve_ik_within_limits(ctx, arm, pre)
    if q_pre is None or into_table(ctx, arm, q_pre):
        return None
    q_grasp = solve_ik_within_limits(ctx, arm, grasp.X_WG, q_pre)
    if q_grasp is None or into_table(ctx, arm, q_grasp):
        return None
    return q_pre, q_grasp, _hover(ctx, params, arm, pre, q_pre)


def into_table(ctx: SkillContext, arm: str, q: np.ndarray) -> bool:
    """Whether the arm at `q` reaches more than `INTO_TABLE_M` below the table's top with its links from the
    elbow on or its hand's boxes (skills/hand.py; the fingers closed, as they are but for the opening a
    grasp needs). The planners check the fingers against the table, not the palm, which is 22 cm wide
    along the finger line: a low grasp from the side with the fingers closing up and down puts it into the
    table, and the arm is held back on the way (oracle seed 39: 5 approaches to pre-grasp poses 2-4 cm
    into the table, all held back)."""
    return lowest_at(ctx, arm, q, _NOTHING_HELD, 0.0) < ctx.cfg.scene.table.top_z - INTO_TABLE_M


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
