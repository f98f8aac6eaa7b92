"""How far along its line the assembly push is at a time: fast over the free part of the gap, slow over
the last stretch, where contact is expected."""
from __future__ import annotations


def travelled(t: float, distance: float, speed: float, final_speed: float, final_m: float) -> float:
    """Distance along the line after `t` s: `speed` until `final_m` before the end, then `final_speed`."""
    fast = max(0.0, distance - final_m)
    if t * speed <= fast:
        return t * speed
    return min(distance, fast + (t - fast / speed) * final_speed)


def motion_duration(distance: float, speed: float, final_speed: float, final_m: float) -> float:
    fast = max(0.0, distance - final_m)
    return fast / speed + (distance - fast) / final_speed
