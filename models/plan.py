"""What a policy (heuristic, oracle, learned; in-process or behind the inference service) returns."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class GraspPose:
    """A gripper pose in the world frame: `X_WG` (4x4) of the Panda hand's TCP frame (the `panda_hand`
    frame moved 0.1034 m along its z axis, between the fingertips). Its z axis is the approach axis
    (from the hand into the object), its y axis the line the fingers close along (the Panda's own
    convention) and its x axis completes the frame: the paper's "gripper x-axis". `part` names the
    piece it grasps."""

    part: str
    X_WG: np.ndarray  # (4, 4)
    contact_point: np.ndarray  # (3,) world
    score: float = float("nan")

    @property
    def approach(self) -> np.ndarray:
        return self.X_WG[:3, 2]

    @property
    def x_axis(self) -> np.ndarray:
        return self.X_WG[:3, 0]


@dataclass(frozen=True)
class AssemblyPlan:
    """Per arm a grasp; the disassembly direction (unit, world frame: part 2 slides away from part 1
    along it); the alignment transformation M (4x4) that carries the assembled object from its
    observed/imaginary pose to the alignment pose; optional per-point affordance scores and the
    candidates considered, for the record."""

    grasps: dict[str, GraspPose]  # arm name -> grasp
    disassembly_dir: np.ndarray  # (3,)
    alignment: np.ndarray  # (4, 4)
    affordance: dict[str, np.ndarray] = field(default_factory=dict)  # part -> (N,) scores in [0,1]
    candidates: dict[str, list[GraspPose]] = field(default_factory=dict)
    source: str = ""  # which policy made it
