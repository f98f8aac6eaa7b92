"""Which grasp set `pick` takes (skills/pick/grasp_choice.py): the order the alignment checks are spent
in, and the choice among the checked sets (where a piece rests, by whether the arm still reaches onto it with
its piece turned in the grip; by fit, then by how much room the hands leave each other)."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from models.plan import AssemblyPlan, GraspPose
from skills.align.reach import CLEAR, CLEAR_WIDE, MEETS
from skills.motion import solve_ik_within_limits
from skills.pick import grasp_choice
from skills.pick.grasp_choice import candidate_sets, choose_grasps
from skills.pick.params import PickParams

ARMS = ("left", "right")


def test_the_first_sets_try_different_grasps_for_both_arms():
    first = candidate_sets([12, 12])[:6]
    assert first[0] == (0, 0)
    for arm in (0, 1):  # no grasp of either arm is in more than half of them (each option k is grasp k // 2)
        assert max(sum(combo[arm] // 2 == g for combo in first) for g in range(6)) <= 3
    assert len(candidate_sets([12, 12])) == 144 and len(set(candidate_sets([12, 12]))) == 144
    assert candidate_sets([4]) == [(0,), (2,), (1,), (3,)]  # one arm: its grasps first, then their flips


def _grasp(part: str, x: float) -> GraspPose:
    X = np.eye(4)
    X[:3, 3] = [x, 0.0, 0.1]
    return GraspPose(part, X, X[:3, 3].copy())


def _rank(grasp: GraspPose) -> int:
    """The candidate's rank, from where `_grasp` put it."""
    return int(round(grasp.X_WG[0, 3] % 1 * 10))


@pytest.fixture
def setup(monkeypatch):
    """Three candidates per arm; every grasp reachable; the alignment check's fit by the candidates'
    x positions (the test's stand-in for the IK search), recorded in the order it is asked."""
    plan = AssemblyPlan(grasps={}, disassembly_dir=np.array([0.0, 1.0, 0.0]), alignment=np.eye(4),
                        candidates={arm: [_grasp(f"piece_{i}", 0.1 * k + i) for k in range(3)]
                                    for i, arm in enumerate(ARMS)})
    plan.grasps.update({arm: c[0] for arm, c in plan.candidates.items()})
    logged, asked = [], []
    ctx = SimpleNamespace(task=SimpleNamespace(tried_grasps={}, parts={"left": "piece_0", "right": "piece_1"},
                                               imaginary_points={}, plan=None, resting={}),
                          log=lambda msg, level="INFO": logged.append(msg))
    monkeypatch.setattr(grasp_choice, "reach_grasp", lambda ctx, params, arm, grasp: (np.zeros(7),) * 3)
    fits: dict[tuple[int, int], int] = {}

    def alignment(ctx, params, plan, hands, poses):
        key = tuple(int(round(hands[arm][0, 3] % 1 * 10)) for arm in ARMS)  # the candidates' ranks
        asked.append(key)
        return fits.get(key, MEETS)

    monkeypatch.setattr(grasp_choice, "alignment", alignment)
    return SimpleNamespace(ctx=ctx, plan=plan, fits=fits, asked=asked, logged=logged)


def test_the_best_fitting_checked_set_is_chosen_and_its_grasps_marked_tried(setup):
    setup.fits[(1, 1)] = CLEAR
    chosen = choose_grasps(setup.ctx, PickParams(alignment_checks=6), list(ARMS), setup.plan, {}, {})
    assert {arm: _rank(c[0]) for arm, c in chosen.grasps.items()} == {"left": 1, "right": 1}
    assert chosen.fit == CLEAR  # what pick's turn seam-down asks (skills/pick/skill.py)
    assert chosen.clears_pieces == {"left": True, "right": True}  # no piece poses known: every grasp clears
    assert setup.ctx.task.tried_grasps == {"left": [1], "right": [1]}
    assert "of 6 grasp sets checked, 1 reach an alignment pose with all clear" in setup.logged[-1]


def test_checks_stop_at_a_set_with_room_to_spare_and_beyond_the_budget_sets_count_as_unreached(setup):
    setup.fits[(0, 0)] = CLEAR_WIDE
    choose_grasps(setup.ctx, PickParams(alignment_checks=6), list(ARMS), setup.plan, {}, {})
    assert setup.asked == [(0, 0)]
    setup.asked.clear()
    setup.ctx.task.tried_grasps.clear()
    setup.fits.clear()
    setup.fits[(2, 2)] = CLEAR_WIDE  # not among the first two sets in order
    chosen = choose_grasps(setup.ctx, PickParams(alignment_checks=2), list(ARMS), setup.plan, {}, {})
    assert len(setup.asked) == 2 and (2, 2) not in setup.asked
    assert [_rank(chosen.grasps[arm][0]) for arm in ARMS] == [0, 0]  # the first in order: all checked ones MEET
    assert chosen.fit == MEETS


def test_among_equal_fits_the_hands_with_room_to_spare_are_chosen(setup):
    """Both pieces at the object's frame, so the hands stand as they will once assembled. Right's first
    candidate, 10 cm beside left's hand, clears it by the clearance (5 mm) but not by HAND_ROOM_M (1 cm);
    its second, 12 cm beside, by both. Every set fits alike: the second is taken."""
    def at(part: str, x: float) -> GraspPose:
        X = np.eye(4)
        X[0, 3] = x
        return GraspPose(part, X, X[:3, 3].copy())

    plan = AssemblyPlan(grasps={}, disassembly_dir=np.array([0.0, 1.0, 0.0]), alignment=np.eye(4),
                        candidates={"left": [at("piece_0", 0.0)], "right": [at("piece_1", 0.1), at("piece_1", 0.12)]})
    setup.ctx.task.grasped = {}
    poses = {"piece_0": np.eye(4), "piece_1": np.eye(4)}
    chosen = choose_grasps(setup.ctx, PickParams(alignment_checks=6), list(ARMS), plan, {}, poses)
    assert chosen.grasps["right"][0].X_WG[0, 3] == pytest.approx(0.12)
    assert chosen.clears_pieces == {"left": True, "right": True}


def test_where_a_piece_rests_a_grasp_that_still_reaches_onto_it_with_its_piece_turned_goes_first(setup, monkeypatch):
    """The table holds left's piece; right's first candidate fits best but reaches onto it only with its piece
    as grasped, its second also with the piece turned ONTO_TURN_DEG either way about the fingers' line."""
    task = setup.ctx.task
    task.resting = {"left": "piece_0"}
    task.moving = lambda arms: tuple(a for a in arms if a not in task.resting)
    task.grasped = {}
    setup.ctx.arms = ARMS
    setup.plan.candidates["right"] = setup.plan.candidates["right"][:2]  # at x = 1.0 and 1.1
    fits = {0: CLEAR_WIDE, 1: CLEAR}
    monkeypatch.setattr(grasp_choice, "alignment",
                        lambda ctx, params, plan, hands, poses: fits[_rank(GraspPose("", hands["right"], None))])
    piece = np.eye(4)
    piece[:3, 3] = [1.0, 0.0, 0.1]  # right's piece at its first grasp's TCP
    turned = []

    def goals_at(ctx, M, direction, gap, in_hand, seeds=None):
        X_GP = in_hand["right"]
        turned.append(X_GP)
        first_grasp = np.linalg.norm(X_GP[:3, 3]) < 1e-9
        return None if first_grasp else {"right": np.zeros(7)}

    monkeypatch.setattr(grasp_choice, "goals_at", goals_at)
    chosen = choose_grasps(setup.ctx, PickParams(alignment_checks=6), ["right"], setup.plan, {},
                           {"piece_1": piece, "piece_0": np.eye(4)})
    assert _rank(chosen.grasps["right"][0]) == 1 and chosen.fit == CLEAR
    assert turned, "the turned pieces were checked"
    half_turn = np.diag([-1.0, -1.0, 1.0])  # a flipped grasp's hand: turned half about its z axis
    for X in turned:  # the piece turned by ONTO_TURN_DEG about the TCP's y axis (after the flip, if any)
        R = min((X[:3, :3], X[:3, :3] @ half_turn), key=lambda R: -np.trace(R))
        angle = np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1)))
        assert angle == pytest.approx(grasp_choice.ONTO_TURN_DEG, abs=1e-6)
        assert np.allclose(R @ [0.0, 1.0, 0.0], [0.0, 1.0, 0.0])


def _tilted_grasp(fingers_up_down: bool) -> np.ndarray:
    """A TCP pose of the left arm 3 cm above the table, approaching 45 deg down towards the other arm, the
    fingers closing across (along x) or up and down (in the approach's vertical plane)."""
    z = np.array([0.0, 1.0, -1.0]) / np.sqrt(2)
    y = np.array([0.0, 1.0, 1.0]) / np.sqrt(2) if fingers_up_down else np.array([1.0, 0.0, 0.0])
    X = np.eye(4)
    X[:3, :3] = np.column_stack([np.cross(y, z), y, z])
    X[:3, 3] = [0.15, -0.3, 0.03]
    return X


def test_a_hand_whose_palm_goes_into_the_table_is_refused_and_a_grasp_clear_of_it_is_reached(cell):
    # Closing up and down, the hand (its palm 11 cm each way along the finger line) goes 2 cm into the table;
    # closing across, it stays 1.4 cm above.
    across, up_down = (solve_ik_within_limits(cell, "left", _tilted_grasp(f)) for f in (False, True))
    assert across is not None and up_down is not None
    assert not grasp_choice.into_table(cell, "left", across)
    assert grasp_choice.into_table(cell, "left", up_down)
    assert not grasp_choice.into_table(cell, "left", np.asarray(cell.cfg.arms[0].q0))
    X = _tilted_grasp(False)
    X[:3, 3] += [-0.15, 0.2, 0.01]  # a reachable one: pre-grasp and grasp poses clear of the table
    assert grasp_choice.reach_grasp(cell, PickParams(), "left", GraspPose("piece_0", X, X[:3, 3].copy())) is not None
