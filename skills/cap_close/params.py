"""`cap_close`'s parameters (robot.yaml: task.states.<state>.params)."""
from __future__ import annotations

from typing import Annotated

from pydantic import Field

from skills.base import GripperForceN, SkillParams


class CapCloseParams(SkillParams):
    meet_xy: Annotated[list[float], Field(min_length=2, max_length=2)] = [0.0, 0.0]
    bottle_lift_m: Annotated[float, Field(ge=0.0, le=0.2)] = 0.03
    set_down: bool = True  # stand the carried bottle back on the table (keep holding it) for the insertion
    carry_speed: Annotated[float, Field(gt=0.0, le=1.0)] = 0.3  # joint moves with pieces held (fraction)
    carry_mps: Annotated[float, Field(gt=0.0, le=0.5)] = 0.15  # the bottle's straight carry to meet_xy (TCP m/s)
    bottle_grasp_height: Annotated[float, Field(gt=0.1, lt=0.9)] = 0.45  # of the bottle's height, preferred
    # above the table: the palm's lower edge ~3 cm below the TCP clears it (at 4 cm link6 touches it)
    bottle_min_grasp_z_m: Annotated[float, Field(ge=0.02, le=0.3)] = 0.045
    max_grasp_radius_m: Annotated[float, Field(gt=0.01, le=0.04)] = 0.036
    max_taper_m: Annotated[float, Field(gt=0.0, le=0.02)] = 0.002  # radius change along the pads
    # between the cap hand's fingertips (the cap seated) and the bottle hand's fingers below them, which
    # sets how far below the rim the bottle is grasped (grasps.neck_keepout; a fixed 5 cm left no grasp
    # on a third of the pill bottles)
    hands_clearance_m: Annotated[float, Field(ge=0.0, le=0.1)] = 0.004
    cap_grip_below_top_m: Annotated[float, Field(ge=0.0, le=0.03)] = 0.008
    pregrasp_m: Annotated[float, Field(ge=0.03, le=0.3)] = 0.10
    grasp_force_n: GripperForceN = 60.0
    cap_grasp_force_n: GripperForceN = 40.0
    min_finger_gap_m: Annotated[float, Field(ge=0.0, le=0.05)] = 0.005
    hover_m: Annotated[float, Field(ge=0.02, le=0.4)] = 0.10  # cap wait height above the rim
    approach_m: Annotated[float, Field(ge=0.005, le=0.1)] = 0.025  # the cap starts this far above seated
    insert_speed_mps: Annotated[float, Field(gt=0.0, le=0.05)] = 0.01
    overshoot_m: Annotated[float, Field(ge=0.0, le=0.01)] = 0.003  # the planned depth beyond seated
    contact_torque_nm: Annotated[float, Field(gt=0.0, le=20.0)] = 1.5
    contact_lag_m: Annotated[float, Field(gt=0.0, le=0.02)] = 0.002
    seated_tol_m: Annotated[float, Field(gt=0.0, le=0.02)] = 0.004  # blocked this close to seated = seated
    search_step_m: Annotated[float, Field(ge=0.0, le=0.005)] = 0.0008  # spiral pitch; 0 = no search
    search_probes: Annotated[int, Field(ge=0, le=60)] = 24
    press_m: Annotated[float, Field(ge=0.0, le=0.01)] = 0.002  # push the released cap this far past contact
    speed: Annotated[float, Field(gt=0.0, le=1.0)] = 0.5
    approach_speed: Annotated[float, Field(gt=0.0, le=1.0)] = 0.2
    settle_s: Annotated[float, Field(ge=0.0, le=2.0)] = 0.3
