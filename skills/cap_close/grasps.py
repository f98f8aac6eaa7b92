"""Where the hands take the bottle (from the side, on a straight part of its body) and the cap (from
above), as TCP poses in the order they are tried."""
from __future__ import annotations

import numpy as np

from models.planner import PlanningError
from skills.cap_close.params import CapCloseParams
from skills.cap_close.upright import SEATED_TOP_ABOVE_RIM_M, Upright
from skills.geometry import turn_about_z

FINGERTIP_BELOW_TCP_M = 0.0115  # the pads' lowest point below the TCP (hw/panda/model.py pad grid)
PAD_HALF_HEIGHT_M = 0.01
YAWS_DEG = (0, 30, -30, 60, -60, 90, -90, 120, -120, 150, -150, 180)  # turns about the vertical, in this order


def neck_keepout(p: CapCloseParams, cap_top_above_tcp: float) -> float:
    """How far below the rim the bottle's grasp has to stay: once the cap is seated, the cap hand's
    fingertips reach this far below the rim (the cap's top `cap_top_above_tcp` above that hand's TCP), the
    bottle hand's fingers PAD_HALF_HEIGHT_M above its grasp, with hands_clearance_m between them."""
    fingertips = cap_top_above_tcp + FINGERTIP_BELOW_TCP_M - SEATED_TOP_ABOVE_RIM_M
    return fingertips + PAD_HALF_HEIGHT_M + p.hands_clearance_m


def bottle_grasps(p: CapCloseParams, table: float, base: np.ndarray, shape: Upright,
                  keepout: float) -> list[np.ndarray]:
    """Side grasps (TCP poses) on the body at least `keepout` below the rim: approach horizontal, fingers
    closing across the axis; first the approach from the arm's base (`base`), then turned about the
    bottle's axis by up to 90 deg each way, each also with the hand flipped about its approach. `table`: the
    table top's height."""
    height = shape.top[2] - table
    z, r = shape.profile[:, 0], shape.profile[:, 1]
    low, high = table + p.bottle_min_grasp_z_m, shape.top[2] - keepout
    # the heights between the table clearance and the neck: the profile's, and the interval's ends (the
    # profile's slices are ~6 mm apart, a short bottle's interval may lie between two of them)
    heights = np.unique(np.r_[z[(z >= low) & (z <= high)], [low, high] if low <= high else []])

    def holds(zi: float) -> bool:
        """The pads (~2 cm tall) squeeze a straight wall narrow enough: a taper would push the bottle round
        the grip."""
        under = r[np.abs(z - zi) <= PAD_HALF_HEIGHT_M]
        return len(under) > 0 and np.ptp(under) <= p.max_taper_m and under.max() <= p.max_grasp_radius_m

    candidates = [float(zi) for zi in heights if holds(zi)]
    if not candidates:
        raise PlanningError(f"no straight part of the bottle's body narrower than max_grasp_radius_m "
                            f"{p.max_grasp_radius_m * 1000:.0f} mm between {(low - table) * 1000:.0f} mm above the "
                            f"table (bottle_min_grasp_z_m) and {keepout * 1000:.0f} mm below the rim (the cap "
                            f"hand's room, {(high - table) * 1000:.0f} mm above the table)")
    z = min(candidates, key=lambda zi: abs(zi - (table + p.bottle_grasp_height * height)))
    centre = shape.point_at(z)
    towards = np.arctan2(*(centre[:2] - base[:2])[::-1])
    out = []
    for turn in np.radians((0, 30, -30, 60, -60, 90, -90)):
        approach = np.array([np.cos(towards + turn), np.sin(towards + turn), 0.0])
        fingers = np.cross([0.0, 0.0, 1.0], approach)
        for flip in (1.0, -1.0):
            X = np.eye(4)
            X[:3, :3] = np.c_[flip * np.cross(fingers, approach), flip * fingers, approach]
            X[:3, 3] = centre
            out.append(X)
    return out


def cap_grasp_height(p: CapCloseParams, table: float, shape: Upright) -> float:
    """The TCP's height for the cap's top-down grasp: cap_grip_below_top_m under its top, higher where the
    fingertips would otherwise reach the table."""
    return max(shape.top[2] - p.cap_grip_below_top_m, table + FINGERTIP_BELOW_TCP_M + 0.002)


def cap_grasps(p: CapCloseParams, table: float, shape: Upright) -> list[np.ndarray]:
    """Top-down grasps (TCP poses) at the cap's centre, every 30 deg of turn, fingertips above the table."""
    z = cap_grasp_height(p, table, shape)
    out = []
    for yaw in np.radians(YAWS_DEG):
        X = np.eye(4)
        X[:3, :3] = turn_about_z(yaw)[:3, :3] @ np.diag([1.0, -1.0, -1.0])
        X[:3, 3] = np.r_[shape.top[:2], z]
        out.append(X)
    return out
