"""How fast the bare sim runs: the plant stepping the scene under the same joint impedance (PD +
gravity compensation) the controller drives, with nothing else in the loop (no trajectory generation,
no skills, no recording, no rendering). The benchmark compares a full run against this."""
from __future__ import annotations

import time

import numpy as np

from hw.sim.backend import SimBackend
from hw.types import JointCommand


def bare_realtime_factor(backend: SimBackend, seconds: float) -> float:
    """Simulated seconds per wall-clock second while both arms hold their start pose for `seconds` of sim
    time, a fresh set point sent every control tick. `backend` is built, not started (building the
    plant is not timed); this closes it."""
    if seconds <= 0:
        raise ValueError(f"seconds must be positive (got {seconds})")
    try:
        backend.start()
        hold = {arm: JointCommand(backend.read(arm).q.copy(), np.zeros(7)) for arm in backend.arms}
        wall0 = time.perf_counter()
        while backend.time() < seconds - 1e-9:
            for arm in backend.arms:
                backend.read(arm)
                backend.command(arm, hold[arm])
            backend.wait_tick()
        return backend.time() / (time.perf_counter() - wall0)
    finally:
        backend.close()
