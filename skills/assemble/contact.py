"""What the arms feel of a contact while they push along a line (`assemble`): the external force at the
TCP against the motion and the TCP lagging its commanded pose, each against a free-motion baseline."""
from __future__ import annotations

import numpy as np

from skills.context import SkillContext


class ContactSense:
    """Per arm, two signals along the arm's direction of motion `u` (world, unit), low-passed:
    - `force`: the external force at the TCP pushing back against the motion, F = (J^T)^+ tau_ext (what the
      real Panda reports as its estimated external wrench), -F . u;
    - `lag`: how far the measured TCP trails the commanded one along u (the impedance giving way).
    `calibrate()` takes the current values as the free-motion baseline; afterwards `felt()` names the
    arms whose force or lag exceeded the baseline by its threshold for `persist_s` in a row."""

    def __init__(self, ctx: SkillContext, motion: dict[str, np.ndarray], force_n: float, lag_m: float, persist_s: float,
                 cutoff_hz: float = 15.0) -> None:
        self.ctx, self.motion = ctx, motion
        self.force_n, self.lag_m, self.persist_s = force_n, lag_m, persist_s
        self.alpha = 1.0 - float(np.exp(-2 * np.pi * cutoff_hz * ctx.period_s))
        self.force = {arm: 0.0 for arm in motion}
        self.lag = {arm: 0.0 for arm in motion}
        self.base_force = {arm: 0.0 for arm in motion}
        self.base_lag = {arm: 0.0 for arm in motion}
        self.calibrated = False
        self._over_since: dict[str, float | None] = {arm: None for arm in motion}
        self._primed = False

    def measure(self, arm: str) -> tuple[float, float]:
        """(force against the motion in N, lag along it in m) this tick, unfiltered."""
        ctx = self.ctx
        state = ctx.state(arm)
        u = self.motion[arm]
        tau = ctx.external_torque(arm)
        J = ctx.kinematics.jacobian(arm, state.q)
        wrench = np.linalg.lstsq(J.T, tau, rcond=1e-3)[0]  # [torque (3), force (3)] at the TCP, world frame
        commanded = ctx.kinematics.tcp_pose(arm, ctx.commanded_q(arm))[:3, 3]
        measured = ctx.kinematics.tcp_pose(arm, state.q)[:3, 3]
        return float(-wrench[3:] @ u), float((commanded - measured) @ u)

    def update(self) -> None:
        for arm in self.motion:
            f, lag = self.measure(arm)
            if not self._primed:
                self.force[arm], self.lag[arm] = f, lag
            else:
                self.force[arm] += self.alpha * (f - self.force[arm])
                self.lag[arm] += self.alpha * (lag - self.lag[arm])
        self._primed = True

    def calibrate(self) -> None:
        self.base_force, self.base_lag = dict(self.force), dict(self.lag)
        self.calibrated = True

    def excess(self, arm: str) -> tuple[float, float]:
        return self.force[arm] - self.base_force[arm], self.lag[arm] - self.base_lag[arm]

    def felt(self) -> dict[str, str]:
        """arm -> what it felt, for the arms whose contact has lasted `persist_s`."""
        if not self.calibrated:
            return {}
        now, out = self.ctx.time(), {}
        for arm in self.motion:
            df, dl = self.excess(arm)
            if df > self.force_n or dl > self.lag_m:
                since = self._over_since[arm]
                self._over_since[arm] = since = now if since is None else since
                if now - since >= self.persist_s:
                    out[arm] = f"{df:+.1f} N against the motion, TCP {dl * 1000:+.1f} mm behind"
            else:
                self._over_since[arm] = None
        return out
