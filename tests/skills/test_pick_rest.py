"""Setting a piece down for the table to hold (skills/pick/rest.py) and the targets that follow from it
(skills/align/targets.py): the piece lands over the site as it lay, and the other piece comes the whole gap;
a piece that no longer lies seam-up is given up."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from skills.align.targets import direction_at, gripper_targets, piece_targets
from skills.pick.params import PickParams
from skills.pick.rest import SITE_SHIFTS_M, YAWS_DEG, rest_poses, rest_spots, rest_yaws
from skills.pick.skill import PickSkill
from skills.task_state import TaskState
from tests.skills.fake_robot import FakeController, fake_context

TABLE_Z = 0.0


def _cup(radius=0.04, height=0.05) -> np.ndarray:
    """A cup's points (model frame): its wall and its bottom, the opening up."""
    a = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    wall = [np.column_stack([radius * np.cos(a), radius * np.sin(a), np.full_like(a, z)]) for z in (0.0, height)]
    return np.vstack([*wall, [[0.0, 0.0, 0.0]]])


def test_a_piece_is_set_down_over_the_site_as_it_lay_its_lowest_point_just_above_the_table():
    points = _cup()
    X_WP = np.eye(4)
    X_WP[:3, 3] = [0.1, -0.25, 0.15]  # lifted
    X_WG = np.eye(4)
    X_WG[:3, :3] = np.diag([1.0, -1.0, -1.0])  # top-down on the rim
    X_WG[:3, 3] = [0.14, -0.25, 0.2]
    site = np.array([0.0, 0.02])
    spots = [(site, yaw) for yaw in rest_yaws(np.array([0.0, 0.0, 1.0]), site, np.array([0.0, 0.6]))]
    options = rest_poses(X_WG, X_WP, points, spots, TABLE_Z, drop_m=0.01)
    assert len(options) == len(YAWS_DEG)
    for X, what in options:
        X_after = X @ np.linalg.inv(X_WG) @ X_WP  # the piece moves rigidly with the hand
        placed = points @ X_after[:3, :3].T + X_after[:3, 3]
        assert placed[:, :2].mean(axis=0) == pytest.approx(site, abs=1e-9)
        assert placed[:, 2].min() == pytest.approx(TABLE_Z + 0.01, abs=1e-9)
        assert X_after[:3, 2] == pytest.approx([0.0, 0.0, 1.0], abs=1e-9)  # still upright: turned about z only
        assert "for the table to hold" in what
    assert np.allclose(options[0][0][:3, :3], X_WG[:3, :3])  # a seam facing up: the first as it lay


def test_a_seam_facing_sideways_is_turned_towards_the_other_arm_first():
    seam = np.array([0.0, -0.9, 0.44])  # up and towards -y; the other arm stands at +y
    yaws = rest_yaws(seam, np.zeros(2), np.array([0.0, 0.6]))
    assert sorted(yaws) == sorted(YAWS_DEG) and abs(yaws[0]) == 180  # half a turn: the seam then faces +y
    assert rest_yaws(np.array([0.9, 0.0, 0.44]), np.zeros(2), np.array([0.0, 0.6]))[0] == 90


def test_the_spots_start_at_the_first_site_then_move_towards_the_other_arm_and_across():
    seam = np.array([0.0, -0.9, 0.44])
    spots = rest_spots(seam, np.zeros(2), np.array([0.0, 0.6]))
    assert len(spots) == len(SITE_SHIFTS_M) * len(YAWS_DEG)
    sites = [tuple(np.round(site, 6)) for site, _ in spots[::len(YAWS_DEG)]]
    assert sites[0] == (0.0, 0.0) and sites[1] == (0.0, 0.1)  # then 10 cm towards the other arm's base (+y)
    assert {abs(x) for x, _ in sites[2:4]} == {0.1}  # and across that line
    assert abs(spots[0][1]) == 180  # at each site, the seam turned towards the other arm first


def test_where_the_table_holds_a_piece_it_stays_at_M_and_the_other_comes_the_whole_gap():
    M = np.eye(4)
    M[:3, 3] = [0.0, 0.0, 0.02]
    d = np.array([0.0, 0.0, 1.0])
    both = piece_targets(M, d, 0.05, ("left", "right"))
    assert both["left"][2, 3] == pytest.approx(-0.03) and both["right"][2, 3] == pytest.approx(0.07)
    rest = piece_targets(M, d, 0.05, ("left", "right"), resting={"left": "piece_0"})
    assert np.allclose(rest["left"], M)
    assert rest["right"][2, 3] == pytest.approx(0.12)  # the same 10 cm between the seams
    grippers = gripper_targets(rest, {"right": np.eye(4)})
    assert set(grippers) == {"right"}  # only the arm that holds a piece gets a target


def test_the_direction_turns_with_the_pose_it_is_carried_to():
    M_from = np.eye(4)
    M_to = np.eye(4)
    M_to[:3, :3] = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # 90 deg about z
    M_to[:3, 3] = [0.3, 0.1, 0.0]  # a translation does not turn it
    assert direction_at(M_from, np.array([1.0, 0.0, 0.0]), M_to) == pytest.approx([0.0, 1.0, 0.0])


@pytest.fixture(scope="module")
def cell():
    """The default two-Panda cell's kinematics in a SkillContext, both arms at q0; two 5 cm cubes, piece_0
    (left's, to set down) and piece_1 (right's) on the table before the right arm, with a top-down grasp on it."""
    from pathlib import Path

    from models.plan import AssemblyPlan, GraspPose
    from runtime.config import load_config
    from runtime.kinematics import Kinematics
    from skills.task_state import TaskState
    from tests.skills.fake_robot import FakeController, fake_context

    cfg = load_config(Path(__file__).resolve().parents[2] / "robot.yaml", [])
    controller = FakeController()
    for arm in cfg.arms:
        controller.measured[arm.name] = replace(controller.measured[arm.name], q=np.asarray(arm.q0, dtype=float))
    grid = np.stack(np.meshgrid(*[np.linspace(-0.025, 0.025, 5)] * 3), axis=-1).reshape(-1, 3)
    cube = grid[np.abs(grid).max(axis=1) >= 0.025 - 1e-9]
    task = TaskState(parts={"left": "piece_0", "right": "piece_1"},
                     imaginary_points={"piece_0": cube, "piece_1": cube + [0.0, 0.0, 0.05]})
    ctx = fake_context(controller, task=task)
    ctx.cfg, ctx.kinematics = cfg, Kinematics(cfg.arms)
    X_W1 = np.eye(4)
    X_W1[:3, 3] = [0.25, 0.25, -0.05 + 0.025]  # piece_1's model frame: its cube on the table at (0.25, 0.25)
    X_WG = np.eye(4)
    X_WG[:3, :3] = np.diag([1.0, -1.0, -1.0])  # top-down
    X_WG[:3, 3] = [0.25, 0.25, 0.04]
    plan = AssemblyPlan(grasps={"right": GraspPose("piece_1", X_WG, X_WG[:3, 3].copy())},
                        disassembly_dir=np.array([0.0, 0.0, 1.0]), alignment=np.eye(4))
    X_W0 = np.eye(4)
    X_W0[:3, 3] = [0.25, -0.25, 0.025]
    return ctx, plan, {"piece_0": X_W0, "piece_1": X_W1}


def test_the_other_arm_reaches_onto_a_piece_at_the_table_centre_not_one_beyond_its_reach(cell):
    from skills.pick.params import PickParams
    from skills.pick.rest import onto

    ctx, plan, poses = cell
    reaches = onto(ctx, PickParams(), plan, "left", poses)
    centre = np.eye(4)
    centre[:3, 3] = [0.0, 0.0, 0.035]
    assert reaches(centre)  # piece_1 10 cm above it, then on it: within the right arm's reach
    far = centre.copy()
    far[:3, 3] = [0.0, -1.3, 0.035]  # beyond the left arm's base: 1.9 m from the right arm's
    assert not reaches(far)


def test_only_spots_where_both_arms_reach_are_kept_in_their_order(cell):
    from models.plan import GraspPose
    from skills.pick.grasp_choice import reach_grasp
    from skills.pick.params import PickParams
    from skills.pick.rest import reached_spots

    ctx, plan, poses = cell
    X_WG = np.eye(4)
    X_WG[:3, :3] = np.diag([1.0, -1.0, -1.0])
    X_WG[:3, 3] = [0.25, -0.25, 0.04]  # top-down on piece_0
    grasp = GraspPose("piece_0", X_WG, X_WG[:3, 3].copy())
    chosen = (grasp, *reach_grasp(ctx, PickParams(), "left", grasp))
    spots = [(np.array([0.0, 1.3]), 0), (np.zeros(2), 90), (np.zeros(2), 0)]  # the first beyond both arms
    assert [yaw for _, yaw in reached_spots(ctx, PickParams(), plan, "left", chosen, poses, spots)] == [90, 0]


@pytest.mark.parametrize("resting_arm", ["left", "right"])
def test_a_piece_on_the_table_whose_seam_no_longer_faces_up_is_given_up_and_one_facing_up_kept(resting_arm):
    """The table holds `resting_arm`'s piece, set down seam-up: the other piece comes onto it from above. Lying
    as it was put it serves; toppled (turned 130 deg about x) the other's way onto it goes down, and `pick`
    gives the rest up (skills/pick/skill.py, `_rest_lost`)."""
    seam_up = np.array([0.0, 0.0, 1.0]) if resting_arm == "left" else np.array([0.0, 0.0, -1.0])  # d, object frame
    task = TaskState(resting={resting_arm: "piece_0"}, resting_direction=seam_up)
    skill = PickSkill(PickParams(), fake_context(FakeController(), task=task))
    assert skill._rest_lost({"piece_0": np.eye(4)}) is None
    assert skill._rest_lost({}) is None  # where it lies is not known
    toppled = np.eye(4)
    a = np.radians(130.0)
    toppled[1:3, 1:3] = [[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]
    why = skill._rest_lost({"piece_0": toppled})
    assert why is not None and "130 deg from facing up" in why
