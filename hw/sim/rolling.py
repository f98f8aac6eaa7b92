"""Rolling resistance for the free bodies, which point contact lacks.

A convex piece touches the table at a point (or an edge), so rolling on its curved outer face dissipates
nothing: a dropped half-bottle rocks like a cradle for tens of seconds (measured: +-5 cm at its model
origin, 1.2 s period, still going after 8 s), and the grasps planned on it close on air. A real shard on a
table stops within a second, through the deformation of the contact patch. Here each free body's angular
velocity decays with a time constant, about its centre of mass (its centre of mass keeps its velocity), once
per control tick: an implicit, unconditionally stable damper. The torque it takes, I w / tau, is a few
1e-4 N m at 1 rad/s for the benchmark's pieces: nothing against a grip, everything against a rocking piece."""
from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import RigidBody


class RollingResistance:
    def __init__(self, plant: MultibodyPlant, bodies: Iterable[RigidBody], time_constant_s: float,
                 period_s: float) -> None:
        """`time_constant_s` 0 switches it off; `period_s`: how often `apply` is called."""
        self._plant = plant
        self._bodies = [(b, np.asarray(b.default_com(), dtype=float)) for b in bodies] if time_constant_s > 0 else []
        self._decay = math.exp(-period_s / time_constant_s) if time_constant_s > 0 else 1.0

    def apply(self, context) -> None:
        plant = self._plant
        for body, com_B in self._bodies:
            V = plant.EvalBodySpatialVelocityInWorld(context, body)
            w = V.rotational()
            if not w.any():
                continue
            com_offset_W = plant.EvalBodyPoseInWorld(context, body).rotation() @ com_B
            v_com = V.translational() + _cross(w, com_offset_W)
            w_new = self._decay * w
            plant.SetFreeBodySpatialVelocity(context, body, SpatialVelocity(w_new, v_com - _cross(w_new, com_offset_W)))


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """`np.cross` of two 3-vectors, the same arithmetic without its overhead (~10x: this runs every tick)."""
    a0, a1, a2 = a.tolist()
    b0, b1, b2 = b.tolist()
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])
