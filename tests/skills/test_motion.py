"""The motion primitives on a fake controller: joint moves arrive, a guarded move ends with its
reaction's reason, a blocked arm ends `move_until_blocked`, a stream ends on its reaction and then holds
the arms where they are, the grippers close with their own forces."""
from __future__ import annotations

import numpy as np

from skills.motion import (COMPLIANT_SPEED, Reaction, close_grippers, goals_for, move_joints, move_until,
                           move_until_blocked, solve_ik_within_limits, stream_tcp)
from tests.skills.fake_robot import FakeController, drive, fake_context

GOAL = np.full(7, 0.5)


def test_move_joints_arrives_and_refuses_nothing_in_range():
    robot = FakeController()
    arrived, ticks = drive(move_joints(fake_context(robot), {"left": GOAL}, speed=0.4, accel=0.2), robot)
    assert arrived and ticks == robot.ticks_to_goal
    assert robot.goals[0][0] == "left" and robot.goals[0][2:] == (0.4, 0.2)


def test_a_guarded_move_ends_with_the_reason_of_its_first_reaction():
    robot = FakeController(ticks_to_goal=100)
    asked: list[float] = []

    def late(elapsed_s: float) -> str:
        asked.append(elapsed_s)
        return "too late" if elapsed_s >= 0.05 else ""

    why, _ = drive(move_until(fake_context(robot), {"left": GOAL}, 1.0, [Reaction(late)]), robot)
    assert why == "too late" and np.isclose(asked[-1], 0.05)
    robot, later = FakeController(ticks_to_goal=3), []
    why, _ = drive(move_until(fake_context(robot), {"left": GOAL}, 1.0,
                              [Reaction(lambda t: "stop"), Reaction(lambda t: later.append(t) or "")]), robot)
    assert why == "stop" and later == []  # the reactions after the one that fired are not asked


def test_a_blocked_arm_ends_move_until_blocked():
    robot = FakeController(blocked_at={"right": np.full(7, 0.2)})
    ctx = fake_context(robot)
    arrived, ticks = drive(move_until_blocked(ctx, {"left": GOAL, "right": GOAL}, 1.0, still_s=0.1), robot)
    assert not arrived
    assert ticks >= robot.ticks_to_goal + round(0.1 / robot.dt)  # at rest for still_s after the trajectories
    free = FakeController()
    assert drive(move_until_blocked(fake_context(free), {"left": GOAL}, 1.0), free)[0]


def test_a_stream_ends_on_its_reaction_and_holds_where_measured():
    robot = FakeController(ticks_to_goal=2)
    ctx = fake_context(robot)
    ctx.solve_ik = lambda arm, X, seed=None, tolerance=None: X[:3, 3].repeat(3)[:7]  # joints from the position
    poses = lambda elapsed_s: {"left": np.eye(4) + np.pad(np.full((3, 1), elapsed_s), ((0, 1), (3, 0)))}
    contact = Reaction(lambda elapsed_s: "contact" if elapsed_s >= 0.1 else "")
    why, ticks = drive(stream_tcp(ctx, ["left"], poses, 0.03, [contact]), robot)
    assert why == "contact"
    streamed = [g for g in robot.goals if g[2] == 1.0]
    assert len(streamed) == 4  # at 0, 0.03, 0.06, 0.09 s
    arm, q, speed, _ = robot.goals[-1]
    assert speed == COMPLIANT_SPEED and np.array_equal(q, robot.measured["left"].q)


def test_a_stream_ends_where_an_arm_has_no_ik_solution_if_asked_to():
    robot = FakeController()
    ctx = fake_context(robot)
    ctx.solve_ik = lambda arm, X, seed=None, tolerance=None: None
    poses = lambda elapsed_s: {"left": np.eye(4), "right": np.eye(4)}
    why, _ = drive(stream_tcp(ctx, ["left", "right"], poses, 0.01, [], unreachable=lambda stuck, t: f"{stuck} stuck"),
                   robot)
    assert why == "['left', 'right'] stuck"


def test_ik_outside_the_joint_limits_is_no_solution():
    ctx = fake_context(FakeController())
    ctx.solve_ik = lambda arm, X, seed=None, tolerance=None: np.full(7, 3.5)
    assert solve_ik_within_limits(ctx, "left", np.eye(4)) is None
    ctx.solve_ik = lambda arm, X, seed=None, tolerance=None: np.full(7, 0.1)
    assert solve_ik_within_limits(ctx, "left", np.eye(4)) is not None


def test_close_grippers_gives_each_arm_its_force():
    robot = FakeController()
    drive(close_grippers(fake_context(robot), {"left": 60.0, "right": 40.0}), robot)
    assert robot.grippers == [("left", 0.0, 60.0), ("right", 0.0, 40.0)]


def test_goals_for_every_arm_or_none_without_solving_the_arms_after_one_that_has_none():
    ctx = fake_context(FakeController())
    asked: list[str] = []

    def ik(arm, X, seed=None, tolerance=None):
        asked.append(arm)
        return None if X[0, 3] > 1.0 else np.full(7, X[0, 3])

    ctx.solve_ik = ik
    near, far = np.eye(4), np.eye(4)
    far[0, 3] = 2.0
    goals = goals_for(ctx, {"left": near, "right": near})
    assert set(goals) == {"left", "right"} and asked == ["left", "right"]
    asked.clear()
    assert goals_for(ctx, {"left": far, "right": near}) is None and asked == ["left"]
