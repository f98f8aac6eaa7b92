"""The carry's path check (skills/align/carry.py) and its way up first where every way dips (`AlignSkill._risen`),
on the default two-Panda cell's kinematics."""
from __future__ import annotations

import numpy as np
import pytest

from skills.align.carry import dips, first_dip, lowest_at
from skills.align.skill import RISES_M, AlignParams, AlignSkill
from skills.hand import FINGER_OPEN_HALF

NOTHING = np.zeros((0, 3))
# The upper arm turned from -2.1 to +2.1 rad, the shoulder forward and the elbow bent: both ends hold the
# hand 44 cm up, half way the forearm points down through the table.
FOLDED = np.array([0.0, 1.0, -2.1, -2.0, 0.0, 1.5, 0.8])
UNFOLDED = FOLDED * [1, 1, -1, 1, 1, 1, 1]


def test_a_held_piece_below_the_hand_is_the_lowest_point(cell):
    q = FOLDED
    hand = lowest_at(cell, "left", q, NOTHING, FINGER_OPEN_HALF)
    X = cell.kinematics.tcp_pose("left", q)
    below = np.array([X[0, 3], X[1, 3], hand - 0.1])  # 10 cm below the hand's lowest point
    piece_G = (below - X[:3, 3]) @ X[:3, :3]
    assert lowest_at(cell, "left", q, piece_G[None], FINGER_OPEN_HALF) == pytest.approx(hand - 0.1, abs=1e-9)


def test_a_motion_through_or_into_the_table_dips_and_one_beside_its_start_does_not(cell):
    table = cell.cfg.scene.table.top_z
    assert min(lowest_at(cell, "left", q, NOTHING, FINGER_OPEN_HALF) for q in (FOLDED, UNFOLDED)) > table + 0.4
    low = dips(cell, "left", FOLDED, UNFOLDED, NOTHING, FINGER_OPEN_HALF)
    assert low is not None and low < table - 0.05
    assert dips(cell, "left", FOLDED, FOLDED + [0.1, 0.0, 0.1, 0.0, 0.1, 0.0, 0.1], NOTHING, FINGER_OPEN_HALF) is None
    down = np.array([0.0, 1.7, 0.0, -0.1, 0.0, 1.5, 0.8])  # the arm stretched out into the table
    assert lowest_at(cell, "left", down, NOTHING, FINGER_OPEN_HALF) < table
    assert dips(cell, "left", FOLDED, down, NOTHING, FINGER_OPEN_HALF) is not None  # ending there too
    # a motion that starts low (a piece just lifted) may stay about as low
    start = FOLDED * [1, 1, 0, 1, 1, 1, 1]
    assert dips(cell, "left", start, start + [0.05, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], NOTHING, FINGER_OPEN_HALF) is None


def test_first_dip_names_the_arm_and_how_low_on_any_leg_of_the_path(cell):
    q0 = {arm: cell.state(arm).q for arm in ("left", "right")}
    halves = {arm: FINGER_OPEN_HALF for arm in q0}
    nothing = {arm: NOTHING for arm in q0}
    up = {**q0, "left": FOLDED}
    assert first_dip(cell, [q0, up], nothing, halves) is None
    why = first_dip(cell, [q0, up, {**up, "left": UNFOLDED}], nothing, halves)
    assert why is not None and why.startswith("left down to -") and why.endswith("cm above the table"), why


@pytest.mark.parametrize("rise", RISES_M)
def test_a_way_up_first_holds_each_hand_as_it_is_that_much_higher(cell, rise):
    """Where every way to every alignment pose dips, `align` has the hands go up first: the same hand pose,
    `rise` higher, solved from where each arm stands."""
    start = {arm.name: np.asarray(arm.q0, dtype=float) for arm in cell.cfg.arms}
    up = AlignSkill(AlignParams(), cell)._risen(start, rise)
    assert up is not None
    for arm, q in up.items():
        X0, X1 = cell.kinematics.tcp_pose(arm, start[arm]), cell.kinematics.tcp_pose(arm, q)
        assert X1[:3, 3] - X0[:3, 3] == pytest.approx([0.0, 0.0, rise], abs=2e-3)
        assert np.degrees(np.arccos(np.clip((np.trace(X0[:3, :3].T @ X1[:3, :3]) - 1) / 2, -1, 1))) < 1.0
        assert np.abs(q - start[arm]).max() < 0.5  # the same IK branch
