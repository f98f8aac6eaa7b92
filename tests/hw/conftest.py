"""Shared helpers for the backend tests: a validated config, a box to grasp, and joint-space motions
driven tick by tick through the backend interface (as the controller drives it)."""
from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
import trimesh

from hw.backend import Backend
from hw.sim.bodies import FreeBody
from hw.types import JointCommand
from runtime.config.loader import validate_config
from runtime.config.schema import RobotConfig


def robot_config(**sections: Any) -> RobotConfig:
    """The default two-arm layout (bases at y = -0.6 and +0.6 facing each other) with `sections` merged
    over it, validated like a robot.yaml."""
    data: dict[str, Any] = {
        "arms": [
            {"name": "left", "base": {"xyz": [0.0, -0.6, 0.0], "rpy_deg": [0, 0, 90]}},
            {"name": "right", "base": {"xyz": [0.0, 0.6, 0.0], "rpy_deg": [0, 0, -90]}},
        ],
        "scene": {"cameras": []},
        "task": {"initial": "idle", "states": {"idle": {"skill": "move", "params": {"arms": {"left": {"named": "ready"}}}}}},
    }
    data.update(sections)
    return validate_config(data, "tests/hw")


def box_body(name: str, size: float, mass: float, xyz: tuple[float, float, float]) -> FreeBody:
    """A cube split into two convex halves along x (a two-part convex decomposition, like a fragment's)."""
    half = trimesh.creation.box(extents=(size / 2, size, size))
    left, right = half.copy(), half.copy()
    left.apply_translation((-size / 4, 0.0, 0.0))
    right.apply_translation((size / 4, 0.0, 0.0))
    X = np.eye(4)
    X[:3, 3] = xyz
    return FreeBody(name=name, hulls=[left, right], mass=mass, X_WB=X)


def hold_for(backend: Backend, seconds: float, q: dict[str, np.ndarray] | None = None) -> None:
    """Command every arm to stay at `q` (default: where it is now) for `seconds`."""
    q = q or {a: backend.read(a).q.copy() for a in backend.arms}
    t_end = backend.time() + seconds
    while backend.time() < t_end - 1e-9:
        for arm in backend.arms:
            backend.command(arm, JointCommand(q[arm], np.zeros(7)))
        backend.wait_tick()


def move_joints(backend: Backend, arm: str, q_goal: np.ndarray, seconds: float) -> None:
    """Move `arm` to `q_goal` along a smooth (minimum-jerk) joint path; the other arms hold."""
    q_start = backend.read(arm).q.copy()
    hold = {a: backend.read(a).q.copy() for a in backend.arms}
    t0 = backend.time()
    while (t := backend.time() - t0) < seconds - 1e-9:
        s = t / seconds
        blend = 10 * s**3 - 15 * s**4 + 6 * s**5
        dblend = (30 * s**2 - 60 * s**3 + 30 * s**4) / seconds
        for a in backend.arms:
            if a == arm:
                backend.command(a, JointCommand(q_start + blend * (q_goal - q_start), dblend * (q_goal - q_start)))
            else:
                backend.command(a, JointCommand(hold[a], np.zeros(7)))
        backend.wait_tick()
    hold[arm] = np.asarray(q_goal, dtype=float)
    hold_for(backend, 0.1, hold)


@pytest.fixture
def sim() -> SimpleNamespace:
    """The helpers above, for the test modules (which cannot import a conftest)."""
    return SimpleNamespace(robot_config=robot_config, box_body=box_body, hold_for=hold_for, move_joints=move_joints)
