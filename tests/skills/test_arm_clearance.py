"""The arm clearance check (skills/arm_clearance.py) on the default two-Panda cell's kinematics."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from runtime.config import load_config
from runtime.kinematics import Kinematics
from skills.arm_clearance import LINK_RADIUS_M, chain_segments, clash, point_segment_distances

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def cell():
    cfg = load_config(ROOT / "robot.yaml", [])
    return cfg, Kinematics(cfg.arms)


def _at(kin: Kinematics, goals: dict[str, np.ndarray]):
    return ({arm: chain_segments(kin.link_poses(arm, q)) for arm, q in goals.items()},
            {arm: kin.tcp_pose(arm, q) for arm, q in goals.items()})


def test_point_segment_distances():
    segments = np.array([[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0], [0.0, 2.0, 0.0]]])
    points = np.array([[0.5, 0.2, 0.0], [-1.0, 0.0, 0.0], [0.0, 3.0, 0.0]])
    np.testing.assert_allclose(point_segment_distances(points, segments), [0.2, 1.0, 1.0])


def test_arms_at_their_start_poses_are_clear_and_an_arm_reaching_across_is_not(cell):
    cfg, kin = cell
    q0 = {arm.name: np.asarray(arm.q0, dtype=float) for arm in cfg.arms}
    segments, tcps = _at(kin, q0)
    nothing = {arm: np.zeros((0, 3)) for arm in q0}
    assert clash(segments, tcps, nothing, 0.005) is None
    # both hands brought to the middle of the table, 4 cm apart: the hands meet
    goals = {}
    for arm, y in (("left", -0.02), ("right", 0.02)):
        target = tcps[arm].copy()
        target[:3, 3] = [0.35, y, 0.35]
        goals[arm] = kin.solve_ik(arm, target, q0[arm])
        assert goals[arm] is not None
    segments, tcps = _at(kin, goals)
    assert clash(segments, tcps, nothing, 0.005) == "the hands of left and right meet"
    for arm, y in (("left", -0.2), ("right", 0.2)):  # 40 cm apart: clear
        target = tcps[arm].copy()
        target[:3, 3] = [0.35, y, 0.35]
        goals[arm] = kin.solve_ik(arm, target, goals[arm])
    segments, tcps = _at(kin, goals)
    assert clash(segments, tcps, nothing, 0.005) is None


def test_a_piece_held_by_one_arm_against_the_other_arms_forearm_is_a_clash(cell):
    cfg, kin = cell
    q0 = {arm.name: np.asarray(arm.q0, dtype=float) for arm in cfg.arms}
    segments, tcps = _at(kin, q0)
    forearm = kin.link_poses("left", q0["left"])
    elbow, wrist = forearm["panda_link4"][:3, 3], forearm["panda_link5"][:3, 3]
    normal = np.cross(wrist - elbow, [1.0, 0.0, 0.0])
    normal /= np.linalg.norm(normal)
    touching = (elbow + wrist) / 2 + (LINK_RADIUS_M - 0.01) * normal + np.random.default_rng(0).normal(0, 0.002, (50, 3))
    apart = touching + 0.1 * normal
    assert clash(segments, tcps, {"left": np.zeros((0, 3)), "right": touching}, 0.005) == \
        "left touches the piece right holds"
    assert clash(segments, tcps, {"left": np.zeros((0, 3)), "right": apart}, 0.005) is None


def test_an_arm_folded_down_onto_the_table_reaches_below_it_and_the_start_pose_does_not(cell):
    from skills.arm_clearance import lowest_link_z

    cfg, kin = cell
    q0 = np.asarray(cfg.arms[0].q0, dtype=float)
    assert lowest_link_z(kin.link_poses("left", q0)) > cfg.scene.table.top_z + 0.1
    folded = q0.copy()
    folded[1], folded[3] = 1.5, -1.0  # shoulder pitched forward, elbow bent down: the wrist goes into the table
    assert lowest_link_z(kin.link_poses("left", folded)) < cfg.scene.table.top_z
