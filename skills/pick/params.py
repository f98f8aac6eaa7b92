"""`pick`'s parameters (robot.yaml: task.states.<state>.params)."""
from __future__ import annotations

from typing import Annotated

from pydantic import Field

from hw.panda import limits as panda
from skills.base import GripperForceN, SkillParams


class PickParams(SkillParams):
    pregrasp_m: Annotated[float, Field(ge=0.02, le=0.3)] = 0.10
    lift_m: Annotated[float, Field(ge=0.0, le=0.4)] = 0.12
    grasp_force_n: GripperForceN = 60.0
    min_finger_gap_m: Annotated[float, Field(ge=0.0, le=panda.GRIPPER_WIDTH_MAX)] = 0.003
    max_disturbance_m: Annotated[float, Field(gt=0.0, le=0.2)] = 0.01
    settle_s: Annotated[float, Field(gt=0.0, le=2.0)] = 0.3
    settle_checks: Annotated[int, Field(ge=0, le=20)] = 8
    hover_z_m: Annotated[float, Field(ge=0.0, le=0.6)] = 0.22  # via point above the table, from above
    speed: Annotated[float, Field(gt=0.0, le=1.0)] = 0.9  # free space; slow only on the approach
    approach_speed: Annotated[float, Field(gt=0.0, le=1.0)] = 0.25
    lift_speed: Annotated[float, Field(gt=0.0, le=1.0)] = 0.5  # the lift, the piece in a friction grasp:
    lift_accel: Annotated[float, Field(gt=0.0, le=1.0)] = 0.15  # ... gently (fractions of the limits)
    # The hold test after the lift: fingers closing more than `max_slide_m` within `hold_test_s` are a slide,
    # unless they close no more than that in one of the `hold_retests` windows after it (the grip settled).
    # A piece that turns slowly in the pads closes them ~1 mm in 0.3 s and is held through the carry (measured:
    # 48 -> 25 mm over 12 s, the pieces then assembled); one sliding out of the grip closes them faster.
    hold_test_s: Annotated[float, Field(ge=0.0, le=2.0)] = 0.3
    max_slide_m: Annotated[float, Field(gt=0.0, le=0.01)] = 0.002
    hold_retests: Annotated[int, Field(ge=0, le=5)] = 1
    # heuristic/service: a held piece's camera registration fits within this, else it counts as carried rigidly.
    max_icp_rms_m: Annotated[float, Field(gt=0.0, le=0.05)] = 0.006
    # The grasps are chosen so that both arms reach an alignment pose `alignment_gap_m` apart (align's gap_m)
    # and assembled, clear of each other and of the other piece by `alignment_clearance_m` (align's
    # clearance_m); each of the first `alignment_checks` grasp sets is checked (an IK search each; the search
    # stops at the first set that clears with room to spare). 24 rather than 6: the oracle then assembled
    # 4 more of 100 novel-instance episodes (seeds 29, 61, 64, 73; 2026-12-25), none fewer; the heuristic 1
    # more of 40.
    alignment_gap_m: Annotated[float, Field(ge=0.0, le=0.3)] = 0.05
    alignment_clearance_m: Annotated[float, Field(ge=0.0, le=0.05)] = 0.005
    alignment_checks: Annotated[int, Field(ge=0, le=200)] = 24
    replan_moved_m: Annotated[float, Field(gt=0.0, le=0.05)] = 0.003  # a retry replans if a piece moved more
    # When no grasp set lets the hands meet (skills/pick/turn.py): a piece is turned seam-down and set down
    # again, at most `max_turns` times an episode, only if its seam faces more than `turn_min_deg` from down
    # and the grasp can set it down with the seam within `turn_max_off_deg` of down (else it tips back).
    max_turns: Annotated[int, Field(ge=0, le=4)] = 2
    turn_min_deg: Annotated[float, Field(ge=0.0, le=180.0)] = 45.0
    turn_max_off_deg: Annotated[float, Field(ge=0.0, le=180.0)] = 60.0
    turn_lift_m: Annotated[float, Field(ge=0.05, le=0.4)] = 0.15
    turn_drop_m: Annotated[float, Field(ge=0.0, le=0.05)] = 0.01
    turn_max_drop_m: Annotated[float, Field(ge=0.0, le=0.1)] = 0.025
    turn_poses: Annotated[int, Field(ge=1, le=36)] = 8  # set-down poses tried (an IK search each)
    # When one arm's hand would meet the other piece whatever grasp it takes and that piece lies with its seam
    # `rest_min_deg` or more from facing down (skills/pick/rest.py): it is set down for the table to hold, at
    # or near `rest_xy` (default the table's centre) where the other arm reaches it, and the other arm brings
    # its piece onto it; tried at most `max_rests` times an episode (0: never).
    max_rests: Annotated[int, Field(ge=0, le=4)] = 2
    rest_min_deg: Annotated[float, Field(ge=90.0, le=180.0)] = 100.0
    rest_xy: tuple[float, float] | None = None


class FittedPickParams(PickParams):
    """`pick` with another planner's grasps (impl learned, service)."""

    # The planner's grasps turned about their approach (and moved along it) until the pads straddle
    # material, as the heuristic's are, else the heuristic's own grasp within `fit_radius_m` of the proposed
    # point (skills/policies/hand_fit.py); false: the grasps as proposed.
    fit_to_hand: bool = True
    fit_radius_m: Annotated[float, Field(ge=0.0, le=0.2)] = 0.05
