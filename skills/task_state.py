"""What the task's skills hand each other, one named field per fact (py_trees' blackboard, typed): the
episode creates it with the scene's asset, `pick` fills the plan and the grasps, `align` the alignment,
`assemble` reads it; `cap_close` keeps its own part. The verdict reads `parts`."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from perception.observation import Observation
from models.plan import AssemblyPlan, GraspPose


@dataclass
class Alignment:
    """Where `align` left the pieces: the assembled object's alignment pose M, the unit disassembly
    direction, each arm's in-hand pose X_G_P (the piece's model frame in the TCP frame), the gap and the
    turn about the direction that made the pose reachable."""

    M: np.ndarray
    direction: np.ndarray
    in_hand: dict[str, np.ndarray]
    gap_m: float
    roll_deg: float


@dataclass
class CapCloseState:
    """What a `cap_close` retry resumes from."""

    roles: dict[str, str] | None = None  # role ("bottle" | "cap") -> arm
    held: dict[str, np.ndarray] = field(default_factory=dict)  # role -> X_GK, its top frame in the TCP frame at the grasp


@dataclass
class TaskState:
    asset: Any = None  # the scene's object (objects' Asset), None without one
    plan: AssemblyPlan | None = None
    plan_observation: Observation | None = None  # the view the plan was made from
    parts: dict[str, str] = field(default_factory=dict)  # arm -> the piece name it handles
    grasped: dict[str, GraspPose] = field(default_factory=dict)  # arm -> the grasp that holds its piece
    tried_grasps: dict[str, list[int]] = field(default_factory=dict)  # arm -> candidates already tried
    tcp_at_grasp: dict[str, np.ndarray] = field(default_factory=dict)  # arm -> measured TCP pose when its fingers closed
    imaginary_points: dict[str, np.ndarray] = field(default_factory=dict)  # part -> (N, 3) imaginary shape, object frame
    imaginary_normals: dict[str, np.ndarray] = field(default_factory=dict)  # part -> (N, 3) its outward normals
    table_registration: dict[str, np.ndarray] = field(default_factory=dict)  # part -> X_W_model on the table
    turns: int = 0  # pieces `pick` turned seam-down so far (skills/pick/turn.py)
    resting: dict[str, str] = field(default_factory=dict)  # arm -> the piece it set down for the table to hold
    # (skills/pick/rest.py): that piece stays where it lies, the other is brought onto it
    rest_tries: int = 0  # ... how often `pick` tried that so far
    # ... the disassembly direction (object frame) its place was chosen by, set with `resting`: the plans after
    # it keep it, so that the other arm aligns along the line the choice checked (a heuristic's new estimate
    # would differ)
    resting_direction: np.ndarray | None = None
    in_hand_measured: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    # ^ arm -> (TCP pose at its grasp, the latest measured X_G_P)
    alignment: Alignment | None = None
    cap_close: CapCloseState = field(default_factory=CapCloseState)

    def moving(self, arms: tuple[str, ...]) -> tuple[str, ...]:
        """The arms that carry a piece to the assembly: all but those whose piece the table holds."""
        return tuple(arm for arm in arms if arm not in self.resting)

    def forget_plan(self) -> None:
        """Drop the plan, the view it came from, the candidates tried and the table registration: the
        next `pick` plans again from a new look."""
        self.plan = None
        self.plan_observation = None
        self.tried_grasps = {}
        self.table_registration = {}
