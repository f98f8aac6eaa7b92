"""The robot bridge's latency on loopback: prints one JSON object.

codec_us: the time to encode and to decode one set point and one state (the fixed binary layout,
transport/packed.py), the mean over 5000 of each.
round_trip_ms_*: a set point from `FrankaBackend` -> the sim twin bridge (applied as soon as it arrives;
the bridge publishes the state again with it applied) -> that state, back at the runtime; measured over
a sinusoid streamed at the control rate, one set point per tick, sent when the tick's state arrives (as
the runtime's loop does). command_age_ms_*: at the bridge, robot time between the stamp of the set point
in force and the start of each tick (the tick's first state; not the re-publications), over every tick
of a whole episode (`configs/move.yaml` with backend.kind=franka, launch twin) run by the runtime.

    PYTHONPATH=. python benchmarks/bridge.py [--ticks 1500]
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import socket
import statistics
import sys
import tempfile
import time
import timeit
from pathlib import Path

import numpy as np
import zenoh

from hw.franka.backend import FrankaBackend
from hw.franka.keys import BridgeKeys
from hw.franka.messages import ArmReport, Setpoint
from hw.franka.spec import BridgeSpec
from hw.types import JointCommand
from runtime.config import load_config
from runtime.episode import run_episode
from transport.zenoh_config import client_config

ROOT = Path(__file__).resolve().parents[1]


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _overrides(launch: str) -> list[str]:
    return ["backend.kind=franka", f"backend.franka.launch={launch}", "recording.enabled=false",
            f"backend.franka.prefix=bench{os.getpid()}",
            f"backend.franka.endpoints={{left: tcp/127.0.0.1:{_port()}, right: tcp/127.0.0.1:{_port()}}}"]


def round_trips(ticks: int) -> list[float]:
    cfg = load_config(ROOT / "configs" / "move.yaml", _overrides("twin"))
    robot = FrankaBackend(BridgeSpec.of(cfg))
    robot.start()
    rtts = []
    try:
        q0 = {a: robot.read(a).q.copy() for a in robot.arms}
        w = 2 * np.pi * 0.5
        for i in range(ticks):
            t = i / cfg.controller.rate_hz
            sent = time.perf_counter()
            robot.command("left", JointCommand(q0["left"] + np.r_[0.1 * np.sin(w * t), np.zeros(6)],
                                               np.r_[0.1 * w * np.cos(w * t), np.zeros(6)]))
            robot.command("right", JointCommand(q0["right"], np.zeros(7)))
            seq = robot._seq["left"]
            with robot._changed:
                if robot._changed.wait_for(lambda: robot._reports["left"].applied_seq >= seq, timeout=0.1):
                    rtts.append((time.perf_counter() - sent) * 1e3)
            robot.wait_tick()
    finally:
        robot.close()
    return rtts


def episode_command_ages() -> tuple[list[float], str]:
    cfg = load_config(ROOT / "configs" / "move.yaml", _overrides("twin"))
    spec = BridgeSpec.of(cfg)
    ages: dict[tuple[str, int], float | None] = {}

    def on_state(sample) -> None:
        report = ArmReport.decode(sample.payload.to_bytes())
        ages.setdefault((report.arm, report.tick), report.command_age_s)  # the tick's first state only

    with zenoh.open(client_config([spec.endpoint(a) for a in spec.arm_names])) as session:
        subs = [session.declare_subscriber(BridgeKeys(spec.franka.prefix).state(arm), on_state)
                for arm in spec.arm_names]
        with tempfile.TemporaryDirectory() as out:
            verdict = run_episode(cfg, Path(out)).verdict
        for sub in subs:
            sub.undeclare()
    streamed = [a * 1e3 for a in ages.values() if a is not None and a < 0.05]  # the ticks that tracked a set point
    return streamed, f"{verdict.status}: {verdict.reason}"


def codec_times(repeats: int = 5000) -> dict[str, float]:
    """Microseconds per encode / decode of a set point and of a state."""
    setpoint = Setpoint("bench", 5, np.zeros(7), np.zeros(7), 1.0, 0.05)
    state = ArmReport("left", 1, 1.0, np.zeros(7), np.zeros(7), np.zeros(7), 0.04, 0.0, 5, 0.002, False, (), "", "Move")
    sent, published = setpoint.encode(), state.encode()
    calls = {"setpoint_encode": setpoint.encode, "setpoint_decode": lambda: Setpoint.decode(sent),
             "state_encode": state.encode, "state_decode": lambda: ArmReport.decode(published)}
    return {name: round(timeit.timeit(call, number=repeats) / repeats * 1e6, 1) for name, call in calls.items()}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--ticks", type=int, default=1500)
    args = parser.parse_args()
    load_before = os.getloadavg()[0]
    codec = codec_times()
    rtts = round_trips(args.ticks)
    ages, status = episode_command_ages()
    print(json.dumps({
        "round_trip_ms_median": round(statistics.median(rtts), 3),
        "round_trip_ms_p99": round(float(np.percentile(rtts, 99)), 3),
        "round_trip_ms_p90": round(float(np.percentile(rtts, 90)), 3),
        "command_age_ms_p99": round(float(np.percentile(ages, 99)), 3),
        "command_age_ms_median": round(statistics.median(ages), 3),
        "codec_us": codec, "round_trips": len(rtts), "episode_ticks": len(ages), "episode_status": status,
        "conditions": {"machine": platform.machine(), "cpus": os.cpu_count(), "load_avg_1m": [round(load_before, 2), round(os.getloadavg()[0], 2)],
                       "python": sys.version.split()[0], "transport": "zenoh peer, tcp/127.0.0.1"},
    }))


if __name__ == "__main__":
    main()
