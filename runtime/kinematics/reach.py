"""A provable test that a TCP pose is out of a Panda's reach, checked before any IK iteration.

The Panda's geometry makes three points easy to follow:
- the shoulder (joint 2's origin) lies on joint 1's axis, so it never moves;
- joint 7's origin (the wrist) lies on the TCP's approach axis (z) at a fixed distance behind the TCP,
  so a TCP pose fixes it;
- joint 6's origin sits at a fixed distance r from the wrist, perpendicular to the approach axis, so it
  lies on a circle around the wrist; its distance d from the shoulder depends on q4 only (the shoulder
  lies on joint 3's axis, joint 6's origin on joint 5's), and d^2 = a + b cos(q4) + c sin(q4) since
  joint 6's origin turns on a circle about joint 4's axis. So d lies in [d_min, d_max], exactly, over
  q4's range.
A pose whose circle lies wholly outside that shell cannot be reached; the test widens the shell by what
the position and orientation tolerances let the TCP move those points. It is a necessary condition only:
a pose it passes may still be unreachable.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

GEOMETRY_TOL_M = 1e-9
# Forward kinematics at joint positions q (7,): the joints' world origins (7, 3), the TCP's pose (4x4).
JointOrigins = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class PandaReach:
    shoulder_W: np.ndarray  # (3,), joint 2's origin in the world
    wrist_behind_tcp_m: float  # joint 7's origin, behind the TCP along its z
    circle_radius_m: float  # joint 6's origin from joint 7's, perpendicular to the TCP's z
    d_min_m: float  # shoulder to joint 6's origin over q4's range
    d_max_m: float

    @classmethod
    def measure(cls, joint_origins: JointOrigins, q4_min: float, q4_max: float) -> "PandaReach":
        """The bound of the arm whose forward kinematics is `joint_origins`; ValueError if its geometry is
        not the Panda's shape the bound relies on (checked at random joint positions)."""
        rng = np.random.default_rng(0)
        origins, X_WG = joint_origins(np.zeros(7))
        shoulder = origins[1]
        wrist_behind = float(np.linalg.norm(X_WG[:3, 3] - origins[6]))
        radius = float(np.linalg.norm(origins[6] - origins[5]))
        d2 = [float(np.sum((joint_origins(np.r_[0, 0, 0, q4, 0, 0, 0])[0][5] - shoulder) ** 2))
              for q4 in (0.0, math.pi / 2, math.pi)]
        a, b = (d2[0] + d2[2]) / 2, (d2[0] - d2[2]) / 2
        c = d2[1] - a
        for _ in range(20):
            q = rng.uniform(-math.pi, math.pi, 7)
            origins, X_WG = joint_origins(q)
            z = X_WG[:3, 2]
            d = np.linalg.norm(origins[5] - shoulder)
            shaped = (np.linalg.norm(origins[1] - shoulder) < GEOMETRY_TOL_M
                      and np.linalg.norm(X_WG[:3, 3] - wrist_behind * z - origins[6]) < GEOMETRY_TOL_M
                      and abs(np.linalg.norm(origins[6] - origins[5]) - radius) < GEOMETRY_TOL_M
                      and abs((origins[6] - origins[5]) @ z) < GEOMETRY_TOL_M
                      and abs(d * d - (a + b * math.cos(q[3]) + c * math.sin(q[3]))) < GEOMETRY_TOL_M)
            if not shaped:
                raise ValueError("the arm's geometry is not a Panda's: no reach bound")
        d_min, d_max = _sinusoid_range(a, b, c, q4_min, q4_max)
        return cls(shoulder, wrist_behind, radius, math.sqrt(max(d_min, 0.0)), math.sqrt(d_max))

    def excludes(self, X_WG: np.ndarray, pos_tol_m: float, rot_tol_rad: float) -> bool:
        """True if no joint positions put the TCP within the tolerances of `X_WG` (4x4)."""
        z = X_WG[:3, 2]
        wrist = X_WG[:3, 3] - self.wrist_behind_tcp_m * z - self.shoulder_W
        r = self.circle_radius_m
        off_axis = np.linalg.norm(wrist - (wrist @ z) * z)
        nearest = math.sqrt(max(wrist @ wrist + r * r - 2 * r * off_axis, 0.0))
        farthest = math.sqrt(wrist @ wrist + r * r + 2 * r * off_axis)
        # A TCP within the tolerances moves the circle's points by at most this much.
        slack_m = pos_tol_m + rot_tol_rad * math.hypot(self.wrist_behind_tcp_m, r) + GEOMETRY_TOL_M
        return bool(nearest > self.d_max_m + slack_m or farthest < self.d_min_m - slack_m)


def _sinusoid_range(a: float, b: float, c: float, lo: float, hi: float) -> tuple[float, float]:
    """Smallest and largest value of a + b cos(x) + c sin(x) for x in [lo, hi]: at an end, or where
    x - atan2(c, b) is a multiple of pi."""
    phase = math.atan2(c, b)
    first, last = math.ceil((lo - phase) / math.pi), math.floor((hi - phase) / math.pi)
    xs = [lo, hi] + [phase + k * math.pi for k in range(first, last + 1)]
    values = [a + b * math.cos(x) + c * math.sin(x) for x in xs]
    return min(values), max(values)
