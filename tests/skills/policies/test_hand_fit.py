from __future__ import annotations

import numpy as np

from models.plan import AssemblyPlan, GraspPose
from models.planner import Policy
from perception.observation import Observation
from skills.policies.hand_fit import HandFitted
from skills.policies.heuristic import HeuristicPolicy, finger_fit
from tests.skills.test_heuristic_policy import ARMS, open_cup

CUPS = {"piece_0": open_cup([0.5, -0.15, 0.0], seed=1), "piece_1": open_cup([0.5, 0.15, 0.0], seed=2)}
OBS = Observation(parts=CUPS, scene=np.zeros((0, 3)), time=0.0)


def grasp(part: str, contact, approach, x_axis, score: float) -> GraspPose:
    z, x = np.asarray(approach, float), np.asarray(x_axis, float)
    X = np.eye(4)
    X[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    X[:3, 3] = contact
    return GraspPose(part=part, X_WG=X, contact_point=np.asarray(contact, float), score=score)


def rim_along(part: str, score: float) -> GraspPose:
    """Top-down at the cup's rim on the +x side, the fingers closing along the wall (they cannot pinch it)."""
    centre = CUPS[part].points.mean(axis=0)
    return grasp(part, [centre[0] + 0.048, centre[1], 0.1], [0, 0, -1], [1, 0, 0], score)


def face_on(part: str, score: float) -> GraspPose:
    """Into the outer wall's face, half-way down: nothing near it can be pinched from there."""
    centre = CUPS[part].points.mean(axis=0)
    return grasp(part, [centre[0] - 0.05, centre[1], 0.03], [1, 0, 0], [0, 0, 1], score)


class Proposer(Policy):
    """A planner whose grasps are fixed: the actor a test wants."""

    name = "proposer"

    def __init__(self, candidates: dict[str, list[GraspPose]]) -> None:
        self.candidates = candidates

    def plan(self, obs, arms, rng) -> AssemblyPlan:
        return AssemblyPlan(grasps={arm: c[0] for arm, c in self.candidates.items()},
                            disassembly_dir=np.array([0.0, 1.0, 0.0]), alignment=np.eye(4),
                            candidates=self.candidates, source=self.name)


def test_a_proposal_the_fingers_cannot_close_on_is_turned_until_they_pinch_the_wall():
    proposed = rim_along("piece_0", 0.9)
    assert finger_fit(proposed.X_WG, CUPS["piece_0"].points, CUPS["piece_0"].points, 0.0) is None
    plan = Proposer({"left": [proposed], "right": [rim_along("piece_1", 0.8)]}).plan(OBS, ARMS, None)
    (fitted,) = HeuristicPolicy().fit_to_hand(OBS, plan, "piece_0", [proposed], np.random.default_rng(0), radius_m=0.0)
    assert np.allclose(fitted.contact_point, proposed.contact_point), "the proposed point is kept"
    assert np.allclose(fitted.approach, proposed.approach), "and its approach"
    assert abs(fitted.X_WG[:3, 1] @ [1.0, 0.0, 0.0]) > 0.85, "the fingers now close across the wall"
    assert finger_fit(fitted.X_WG, CUPS["piece_0"].points, CUPS["piece_0"].points, 0.0) is not None
    assert fitted.score == 0.9, "the proposer's score stays"


def test_proposals_nothing_fits_come_last_unchanged_and_a_nearby_point_rescues_one():
    far, near = face_on("piece_0", 0.9), rim_along("piece_0", 0.5)
    plan = Proposer({"left": [far, near], "right": [rim_along("piece_1", 0.8)]}).plan(OBS, ARMS, None)
    policy = HeuristicPolicy()
    alone = policy.fit_to_hand(OBS, plan, "piece_0", [far, near], np.random.default_rng(0), radius_m=0.0)
    assert [g.score for g in alone] == [0.5, 0.9], "the one that fits first; the one nothing fits after it"
    assert alone[1] is far
    # Within 9 cm of the face-on point lies the rim: the heuristic's own grasp there is taken instead.
    rescued = policy.fit_to_hand(OBS, plan, "piece_0", [far], np.random.default_rng(0), radius_m=0.09)[0]
    assert rescued is not far and rescued.contact_point[2] > 0.085
    assert np.linalg.norm(rescued.contact_point - far.contact_point) <= 0.09
    assert finger_fit(rescued.X_WG, CUPS["piece_0"].points, CUPS["piece_0"].points, 0.0) is not None


def test_hand_fitted_keeps_the_proposers_direction_alignment_and_order():
    proposer = Proposer({"left": [rim_along("piece_0", 0.9), face_on("piece_0", 0.1)],
                         "right": [rim_along("piece_1", 0.8)]})
    raw = proposer.plan(OBS, ARMS, None)
    plan = HandFitted(proposer, HeuristicPolicy(), radius_m=0.0).plan(OBS, ARMS, np.random.default_rng(0))
    assert plan.source == "proposer" and np.array_equal(plan.disassembly_dir, raw.disassembly_dir)
    assert [g.score for g in plan.candidates["left"]] == [0.9, 0.1]
    assert plan.grasps["left"] is plan.candidates["left"][0]
    for arm, part in zip(ARMS, CUPS):
        X = plan.grasps[arm].X_WG
        assert finger_fit(X, CUPS[part].points, CUPS[part].points, 0.0) is not None
