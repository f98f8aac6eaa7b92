"""`runtime check robot.yaml --hardware`: before a first run, ask every bridge and camera what it sees
and print one table of what is wrong. It reads only: no set point, no runtime token (so the bridges keep
holding their arms)."""
from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import zenoh

from hw.franka.cli import ask
from hw.franka.keys import BridgeKeys
from hw.franka.messages import ArmReport
from hw.franka.spec import BridgeSpec
from hw.realtime_priority import fifo_allowed
from transport.zenoh_config import client_config

Q0_TOLERANCE_RAD = 0.05  # the episode starts from q0 on the sim: a real arm elsewhere makes another episode
MIN_SUCCESS_RATE = 0.95  # libfranka's control_command_success_rate below this: fix the network / kernel first
LISTEN_S = 2.0


@dataclass(frozen=True)
class Row:
    what: str
    found: str
    problem: str = ""


def _arm_rows(spec: BridgeSpec, arm: str, reports: list[ArmReport]) -> list[Row]:
    try:
        before = ask(spec, arm, "info")
    except Exception as error:  # noqa: BLE001 - every failure is a row of the table
        return [Row(f"{arm}: bridge", spec.endpoint(arm), f"unreachable: {error}")]
    rows = [Row(f"{arm}: driver", f"{before['driver']}: {before['library_version']}; {before['robot_version']}")]
    rows.append(Row(f"{arm}: mode", str(before["mode"]), "" if before["mode"] in ("Idle", "Move") else
                    "not ready: clear it at the robot (or `runtime robot recover`)"))
    rows.append(Row(f"{arm}: faults", ", ".join(before["faults"]) or "none",
                    f"recover with `runtime robot recover robot.yaml --arm {arm}`" if before["faults"] else ""))
    if not reports:
        return rows + [Row(f"{arm}: state stream", "nothing", f"no state within {LISTEN_S:g} s")]
    span = reports[-1].time - reports[0].time
    rate = (len(reports) - 1) / span if span > 0 else 0.0
    rows.append(Row(f"{arm}: state stream", f"{rate:.0f} Hz", "" if rate >= 0.9 * spec.control.rate_hz else
                    f"below the {spec.control.rate_hz:g} Hz control rate"))
    q = reports[-1].q
    q0 = np.asarray(spec.arms[spec.index(arm)].q0)
    off = np.abs(q - q0)
    rows.append(Row(f"{arm}: q vs q0", f"max {off.max():.3f} rad (joint {int(off.argmax()) + 1})",
                    "" if off.max() <= Q0_TOLERANCE_RAD else "move the arm to the config's q0 first"))
    outside = np.flatnonzero((q < spec.limits.q_min()) | (q > spec.limits.q_max()))
    rows.append(Row(f"{arm}: joint range", "inside" if not outside.size else f"joints {list(outside + 1)} outside",
                    "" if not outside.size else "guide the arm back inside the range (with margin)"))
    after = ask(spec, arm, "info")
    rates = [r for r in (before["control_success_rate"], after["control_success_rate"]) if r is not None]
    worst = min(rates) if rates else None
    rows.append(Row(f"{arm}: control success", "unknown" if worst is None else f"{worst:.3f}",
                    "" if worst is None or worst >= MIN_SUCCESS_RATE else
                    "packets late: real-time kernel, a direct cable, libfranka's communication_test"))
    return rows


def _camera_rows(spec: BridgeSpec) -> list[Row]:
    if spec.franka.launch == "twin":
        return [Row(f"camera {c.name}", "rendered by the twin") for c in spec.scene.cameras]
    rows = []
    for camera in spec.scene.cameras:
        if camera.name not in spec.franka.cameras:
            rows.append(Row(f"camera {camera.name}", "no source", f"add backend.franka.cameras.{camera.name}"))
    for name, cam in spec.franka.cameras.items():
        try:
            from hw.franka.realsense import RealSenseCamera

            source = RealSenseCamera.open(name, cam)
            try:
                frame = source.frame()
            finally:
                source.close()
            valid = float(np.mean(np.isfinite(frame.depth) & (frame.depth > 0)))
            rows.append(Row(f"camera {name}", f"{frame.intrinsics.width}x{frame.intrinsics.height}, "
                            f"{valid:.0%} depth", "" if valid > 0.5 else "most of the depth image is empty"))
        except Exception as error:  # noqa: BLE001
            rows.append(Row(f"camera {name}", cam.serial or "any", f"{type(error).__name__}: {error}"))
    return rows


def _priority_row(priority: int | None) -> Row:
    """Whether the runtime's loop will get its real-time priority on this machine."""
    what = "runtime loop: scheduling"
    if priority is None:
        return Row(what, "time-shared (controller.realtime_priority: null)")
    if fifo_allowed(priority):
        return Row(what, f"SCHED_FIFO {priority}")
    return Row(what, f"SCHED_FIFO {priority} refused", "give this user an rtprio limit (/etc/security/limits.conf: "
               f"'<user> - rtprio {priority}') or set controller.realtime_priority: null")


def preflight(spec: BridgeSpec, say: Callable[[str], None]) -> bool:
    """Print the table; True when nothing is wrong."""
    keys = BridgeKeys(spec.franka.prefix)
    reports: dict[str, list[ArmReport]] = {arm: [] for arm in spec.arm_names}
    with zenoh.open(client_config([spec.endpoint(arm) for arm in spec.arm_names])) as session:
        subscribers = [session.declare_subscriber(keys.state(arm), lambda s, a=arm: reports[a].append(
            ArmReport.decode(s.payload.to_bytes()))) for arm in spec.arm_names]
        time.sleep(LISTEN_S)
        for subscriber in subscribers:
            subscriber.undeclare()
        rows = [row for arm in spec.arm_names for row in _arm_rows(spec, arm, list(reports[arm]))]
    rows += _camera_rows(spec) + [_priority_row(spec.control.realtime_priority)]
    width = max(len(r.what) for r in rows)
    found = max(len(r.found) for r in rows)
    for r in rows:
        say(f"{r.what:<{width}}  {r.found:<{found}}  {'PROBLEM: ' + r.problem if r.problem else 'ok'}")
    problems = sum(1 for r in rows if r.problem)
    say(f"{problems} problem{'s' if problems != 1 else ''}" if problems else "hardware OK")
    return not problems


