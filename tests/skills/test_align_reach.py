"""Which alignment poses count as reached (skills/align/reach.py), on the default two-Panda cell's kinematics."""
from __future__ import annotations

import numpy as np
import pytest

from skills.align.reach import clear_of_table
from skills.hand import FINGER_OPEN_HALF
from tests.skills.test_align_carry import FOLDED


@pytest.mark.parametrize("height, resting, clear", [(0.10, False, True), (0.005, False, False), (-0.02, False, False),
                                                    (-0.005, True, True), (-0.05, True, False)])
def test_a_pose_that_puts_the_held_piece_into_the_table_is_not_clear_of_it(cell, height, resting, clear):
    """An IK solution is no way to align where the piece in the hand would be in the table (the oracle's
    seed 31 had its held piece 14 cm below the table top at the one pose above the piece on the table); with
    both pieces held it keeps the carry's clearance, with one resting on the table it may come down to it."""
    X = cell.kinematics.tcp_pose("left", FOLDED)  # the hand 52 cm up
    below = np.array([X[0, 3], X[1, 3], cell.cfg.scene.table.top_z + height])  # the piece's lowest point
    cell.task.parts["left"] = "piece_0"
    if resting:
        cell.task.resting["right"] = "piece_1"
    cell.task.imaginary_points["piece_0"] = np.tile((below - X[:3, 3]) @ X[:3, :3], (8, 1))  # in the TCP frame
    try:
        assert clear_of_table(cell, {"left": FOLDED}, {"left": np.eye(4)}, {"left": FINGER_OPEN_HALF}) is clear
    finally:
        cell.task.parts.pop("left")
        cell.task.imaginary_points.pop("piece_0")
        cell.task.resting.pop("right", None)
