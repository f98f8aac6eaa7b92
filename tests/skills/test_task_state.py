"""The task's shared state: a replan forgets the plan and what came with it, and keeps the grasps."""
from __future__ import annotations

import numpy as np

from skills.task_state import TaskState


def test_forget_plan_drops_the_plan_its_view_the_tried_candidates_and_the_registration():
    task = TaskState(asset="box", plan="a plan", plan_observation="its view", parts={"left": "piece_0"})
    task.tried_grasps["left"] = [0, 1]
    task.table_registration["piece_0"] = np.eye(4)
    task.tcp_at_grasp["left"] = np.eye(4)
    task.forget_plan()
    assert task.plan is None and task.plan_observation is None
    assert task.tried_grasps == {} and task.table_registration == {}
    assert task.asset == "box" and task.parts == {"left": "piece_0"} and "left" in task.tcp_at_grasp


def test_the_arm_whose_piece_the_table_holds_does_not_move_and_a_replan_keeps_it_so():
    task = TaskState(parts={"left": "piece_0", "right": "piece_1"})
    assert task.moving(("left", "right")) == ("left", "right")
    task.resting["left"] = "piece_0"
    task.forget_plan()
    assert task.moving(("left", "right")) == ("right",)
