"""The oracle's grasp measures: the squeeze (pads on faces normal to the finger line score 1, on slanted
faces less: the closing fingers would turn the piece there), the pads' checks on many poses at once, the
solid test, and the pairing of the two arms' grasps (hands that clear each other once assembled first,
those with room to spare before them)."""
from __future__ import annotations

import numpy as np
import pytest
import trimesh

from models.plan import GraspPose
from skills.geometry import rotation_about, sample_surface
from skills.policies.oracle import OracleParams, OraclePolicy, solid_between


def _squeeze_of_box(turn_deg: float) -> float:
    box = trimesh.creation.box(extents=(0.04, 0.04, 0.04))
    points, normals = sample_surface(box, 20000, np.random.default_rng(0))
    a = np.radians(turn_deg)
    finger_line = np.array([np.cos(a), np.sin(a), 0.0])  # the gripper's y axis, across the box
    y = points @ finger_line
    near = np.abs(points @ np.array([-np.sin(a), np.cos(a), 0.0])) <= 0.01  # under the 2 cm wide pads
    near &= np.abs(points[:, 2]) <= 0.012
    return OraclePolicy._squeeze(y[near], np.abs(normals[near] @ finger_line), y[near].min(), y[near].max())


def test_square_pads_score_one_slanted_less():
    assert _squeeze_of_box(0.0) > 0.99
    assert 0.6 < _squeeze_of_box(40.0) < 0.85


def _grasp_across_y(x: float) -> np.ndarray:
    """A top-down grasp at (x, 0), the fingers closing along world y."""
    X = np.eye(4)
    X[:3, :3] = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])
    X[:3, 3] = [x, 0.0, 0.0]
    return X


def test_a_grasp_across_a_hollow_is_not_solid_a_wall_pinch_and_a_block_are():
    outer = trimesh.creation.box(extents=(0.06, 0.06, 0.04))
    inner = trimesh.creation.box(extents=(0.05, 0.05, 0.06))
    shell = outer.difference(inner)  # a square tube, 5 mm walls: the hollow runs along z
    assert shell.is_watertight
    X_WP = np.eye(4)
    assert not solid_between(shell, X_WP, _grasp_across_y(0.0), (-0.03, 0.03))  # both walls, the hollow between
    assert solid_between(shell, X_WP, _grasp_across_y(0.0), (0.025, 0.03))  # one wall, pinched
    block = trimesh.creation.box(extents=(0.06, 0.06, 0.04))
    assert solid_between(block, X_WP, _grasp_across_y(0.0), (-0.03, 0.03))


class _Cubes:
    """An asset of two 2 cm cubes, piece_0 at the object's origin and piece_1 10 cm along y."""

    class _Piece:
        def __init__(self, y: float) -> None:
            self._mesh = trimesh.creation.box(extents=(0.02, 0.02, 0.02)).subdivide().subdivide()
            self._mesh.apply_translation([0.0, y, 0.0])

        def mesh(self) -> trimesh.Trimesh:
            return self._mesh

    def __init__(self) -> None:
        self._pieces = {"piece_0": self._Piece(0.0), "piece_1": self._Piece(0.1)}

    def piece(self, name: str):
        return self._pieces[name]


def _hand(y: float, head_on: bool) -> np.ndarray:
    X = np.diag([1.0, -1.0, -1.0, 1.0]) if head_on else np.eye(4)
    X[1, 3] = y
    return X


def test_the_grasps_that_clear_each_other_once_assembled_lead_both_lists():
    """Left's first grasp (5 cm off its cube: the fingers find nothing and stay open) meets every right
    grasp; right's first likewise meets every left grasp. Left's second and right's second, each closed
    on its cube, are 2.8 cm apart: that pair leads."""
    at = {"left": ("piece_0", (0.05, 0.0), False), "right": ("piece_1", (0.05, 0.1), True)}
    grasps = {arm: [GraspPose(part, _hand(y, head_on), np.zeros(3)) for y in ys] for arm, (part, ys, head_on) in at.items()}
    oracle = OraclePolicy(truth=None, asset=_Cubes())
    paired = oracle._pair(grasps, ("left", "right"), {"left": np.eye(4), "right": np.eye(4)})
    assert [g.X_WG[1, 3] for g in paired["left"]] == [0.0, 0.05]
    assert [g.X_WG[1, 3] for g in paired["right"]] == [0.1, 0.05]


def test_the_pairs_with_room_to_spare_lead_those_that_barely_clear():
    """Right's first grasp, 9.5 cm along y (half a centimetre off its cube's centre), clears left's hand
    once assembled by 4 mm but not by `pair_clearance_m` = 1 cm; its second, on the cube's centre, by 1 cm:
    the second leads (a few mm of slip in the grip would close the first pair's gap)."""
    grasps = {"left": [GraspPose("piece_0", _hand(0.0, False), np.zeros(3))],
              "right": [GraspPose("piece_1", _hand(y, True), np.zeros(3)) for y in (0.095, 0.1)]}
    oracle = OraclePolicy(truth=None, asset=_Cubes())
    assert oracle.params.pair_clearance_m == 0.01
    paired = oracle._pair(grasps, ("left", "right"), {"left": np.eye(4), "right": np.eye(4)})
    assert [g.X_WG[1, 3] for g in paired["right"]] == [0.1, 0.095]


def test_the_pads_hold_a_cube_squarely_across_its_faces_and_not_beside_it_or_across_its_diagonal():
    """`_pads_hold` checks all grasp poses at once: across the faces of a 3 cm cube it holds (span 3 cm,
    squeeze 1); 6 cm beside the cube nothing is between the pads; turned 45 deg the pads land on the
    cube's vertical edges, lines the cube would pivot about."""
    cube = trimesh.creation.box(extents=(0.03, 0.03, 0.03))
    points, normals = sample_surface(cube, 20000, np.random.default_rng(0))
    down = np.diag([1.0, -1.0, -1.0])  # approach (z) straight down, the finger line (y) along -y
    poses = np.tile(np.eye(4), (3, 1, 1))
    poses[:, :3, :3] = down
    poses[1, 0, 3] = 0.06
    poses[2, :3, :3] = rotation_about(np.array([0.0, 0.0, 1.0]), np.radians(45)) @ down
    oracle = OraclePolicy(truth=None, asset=_Cubes())
    (held, span, squeeze), (beside, _, _), (diagonal, _, _) = oracle._pads_hold(poses, points, normals, True)
    assert held is not None and span[1] - span[0] == pytest.approx(0.03, abs=1e-3) and squeeze > 0.99
    assert beside is None
    assert diagonal is None


def test_a_piece_with_few_grasps_gets_more_contact_points_before_the_oracle_gives_up():
    """A 3 x 3 x 4 cm tab on a 30 x 30 cm slab lying flat: the tab is 3 % of the surface, the only place the
    fingers pinch. Ten contact points hardly ever land there (no grasp on any of these seeds with ten
    alone); with `DENSER` times as many tried before giving up, most seeds find one."""
    from models.planner import PlanningError

    slab = trimesh.creation.box(extents=(0.3, 0.3, 0.01))
    slab.apply_translation((0.0, 0.0, 0.005))
    tab = trimesh.creation.box(extents=(0.03, 0.03, 0.04))
    tab.apply_translation((0.0, 0.0, 0.03))
    shape = trimesh.util.concatenate([slab, tab])

    class Piece:
        name, com = "piece_0", shape.centroid

        @staticmethod
        def mesh() -> trimesh.Trimesh:
            return shape

    class Asset:
        pieces = [Piece()]

        def piece(self, name: str):
            return Piece()

    oracle = OraclePolicy(truth=None, asset=Asset(), params=OracleParams(samples=10))
    found = 0
    for seed in range(8):
        try:
            grasps = oracle.grasp_candidates("left", "piece_0", np.eye(4), np.eye(4), np.array([0.0, 1.0, 0.0]),
                                             np.full((1, 3), 5.0), np.random.default_rng(seed))
        except PlanningError:
            continue
        found += 1
        assert all(abs(g.contact_point[0]) <= 0.016 and abs(g.contact_point[1]) <= 0.016 for g in grasps)
    assert found >= 5
