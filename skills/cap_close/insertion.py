"""The cap's last centimetres: a straight descent that stops on contact (the joints' external torque
rising, or the TCP lagging the streamed goal), the spiral of probes a blocked descent searches, and the
release and press with the closed fingertips."""
from __future__ import annotations

from typing import Generator

import numpy as np

from hw.panda import limits as panda
from skills.cap_close.grasps import FINGERTIP_BELOW_TCP_M
from skills.cap_close.params import CapCloseParams
from skills.context import SkillContext
from skills.geometry import frame_with_z
from skills.motion import Reaction, move_until_blocked, solve_ik_within_limits, stream_tcp

TORQUE_BASELINE_TICKS = 50  # the torque's low-pass settles this long before the descent
REPLAN_S = 0.02


def descend(ctx: SkillContext, p: CapCloseParams, arm: str, start: np.ndarray,
            end: np.ndarray) -> Generator[None, None, float]:
    """Go to `start`, then stream the TCP towards `end` at insert_speed_mps until contact; how far it
    went (m, along the line, measured at the encoders)."""
    q0 = solve_ik_within_limits(ctx, arm, start, ctx.state(arm).q, precise=True)
    if q0 is not None:
        yield from move_until_blocked(ctx, {arm: q0}, p.approach_speed)
    line = end[:3, 3] - start[:3, 3]
    length = float(np.linalg.norm(line))
    direction = line / length
    tau = ctx.external_torque(arm)
    for _ in range(TORQUE_BASELINE_TICKS):
        tau = 0.95 * tau + 0.05 * ctx.external_torque(arm)  # low-passed
        yield
    tau0 = tau
    origin = ctx.tcp_pose(arm)[:3, 3]
    commanded = went = 0.0

    def goal(elapsed_s: float) -> dict[str, np.ndarray]:
        nonlocal commanded
        commanded = min(length, (elapsed_s + 2 * REPLAN_S) * p.insert_speed_mps)
        X = start.copy()
        X[:3, 3] += direction * commanded
        return {arm: X}

    def contact(_elapsed_s: float) -> str:
        nonlocal tau, went
        tau = 0.95 * tau + 0.05 * ctx.external_torque(arm)  # low-passed
        went = float((ctx.tcp_pose(arm)[:3, 3] - origin) @ direction)
        felt = float(np.max(np.abs(tau - tau0)))
        return "contact" if felt > p.contact_torque_nm or commanded - went > p.contact_lag_m else ""

    def line_done(elapsed_s: float) -> str:
        return "end of the line" if went >= length - 5e-4 or elapsed_s > length / p.insert_speed_mps + 2.0 else ""

    yield from stream_tcp(ctx, [arm], goal, REPLAN_S, [Reaction(contact), Reaction(line_done)], precise=True)
    yield from ctx.wait(0.1)
    return float((ctx.tcp_pose(arm)[:3, 3] - origin) @ direction)


def spiral(k: int, pitch: float, axis: np.ndarray) -> np.ndarray:
    """The k-th probe of an Archimedean spiral (points ~one pitch apart) in the plane normal to `axis`."""
    if k == 0 or pitch == 0.0:
        return np.zeros(3)
    angle = np.sqrt(4 * np.pi * k)
    radius = pitch * angle / (2 * np.pi)
    R = frame_with_z(axis)
    return R @ np.array([radius * np.cos(angle), radius * np.sin(angle), 0.0])


def release_and_press(ctx: SkillContext, p: CapCloseParams, arm: str, axis: np.ndarray,
                      cap_top_above_tcp: float) -> Generator[None, None, None]:
    """Open, back off along the neck's axis, and press the cap down with the closed fingertips, from just
    above the cap's top (`cap_top_above_tcp` above the TCP as it was held)."""
    ctx.set_gripper(arm, panda.GRIPPER_WIDTH_MAX)
    ctx.task.cap_close.held.pop("cap", None)  # released: a retry picks it up again
    yield from ctx.wait(2.0, until=lambda: ctx.state(arm).gripper_width > panda.GRIPPER_WIDTH_MAX - 0.002)
    X = ctx.tcp_pose(arm)
    up = X.copy()
    up[:3, 3] += axis * 0.04
    q = solve_ik_within_limits(ctx, arm, up, ctx.state(arm).q)
    if q is not None:
        yield from move_until_blocked(ctx, {arm: q}, p.approach_speed)
    if p.press_m > 0.0:
        ctx.set_gripper(arm, 0.0)
        yield from ctx.wait(2.0, until=lambda: ctx.state(arm).gripper_width < 0.002)
        # the closed fingertips FINGERTIP_BELOW_TCP_M below the TCP: there, they touch the cap's top
        press = X.copy()
        press[:3, 3] += axis * (FINGERTIP_BELOW_TCP_M + cap_top_above_tcp)
        end = press.copy()
        end[:3, 3] -= axis * (0.01 + p.press_m)
        start = press.copy()
        start[:3, 3] += axis * 0.01
        yield from descend(ctx, p, arm, start, end)
        q = solve_ik_within_limits(ctx, arm, up, ctx.state(arm).q)
        if q is not None:
            yield from move_until_blocked(ctx, {arm: q}, p.approach_speed)
    yield from ctx.wait(p.settle_s)
