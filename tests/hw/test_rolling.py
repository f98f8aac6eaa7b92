"""Rolling resistance (hw/sim/rolling.py): a half-cylinder tipped onto its curved face rocks like a cradle
under point contact (and gains energy doing it: the solver's, not the world's); with the resistance it
comes to rest within a couple of seconds, and without it it is still rocking."""
from __future__ import annotations

import numpy as np
import pytest
import trimesh

from hw.sim.backend import SimBackend
from hw.sim.bodies import FreeBody

RADIUS, LENGTH = 0.04, 0.10


def half_cylinder(tilt_deg: float) -> FreeBody:
    """A solid half-cylinder (axis along x, flat face up), tipped about its axis, resting on the table."""
    angles = np.linspace(np.pi, 2 * np.pi, 25)
    arc = np.column_stack([RADIUS * np.cos(angles), RADIUS * np.sin(angles)])  # (y, z), the lower half
    lower = trimesh.convex.convex_hull(np.array([(x, y, z) for x in (-LENGTH / 2, LENGTH / 2) for y, z in arc]))
    X = np.eye(4)
    X[:3, :3] = trimesh.transformations.rotation_matrix(np.radians(tilt_deg), [1, 0, 0])[:3, :3]
    X[:3, 3] = (0.0, -0.25, RADIUS + 0.001)
    return FreeBody(name="cradle", hulls=[lower], mass=0.2, X_WB=X)


def largest_turn_deg(sim, damping_s: float, settle_s: float, watch_s: float) -> float:
    """How far (deg) the tipped half-cylinder turns from where it is after `settle_s`, over `watch_s`."""
    cfg = sim.robot_config(backend={"kind": "sim", "sim": {"rolling_damping_s": damping_s}})
    backend = SimBackend(cfg.backend.sim, cfg.arms, cfg.controller, cfg.scene, pieces=[half_cylinder(25.0)])
    backend.start()
    sim.hold_for(backend, settle_s)
    truth = backend.truth()
    start = truth.object_poses()["cradle"][:3, :3]
    turns = []
    for _ in range(10):
        sim.hold_for(backend, watch_s / 10)
        R = start.T @ truth.object_poses()["cradle"][:3, :3]
        turns.append(np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1.0, 1.0))))
    return max(turns)


@pytest.mark.parametrize("damping_s, rests", [(0.1, True), (0.0, False)])
def test_a_tipped_half_cylinder_comes_to_rest_only_with_rolling_resistance(sim, damping_s, rests):
    turn = largest_turn_deg(sim, damping_s, settle_s=2.0, watch_s=1.0)
    assert (turn < 1.0) == rests, turn
