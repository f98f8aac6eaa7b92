"""The bridge processes: `serve_arm` on a robot PC (one arm, its driver), `serve_twin` on any machine
(every arm of the sim twin). Each listens on its arms' endpoints, holds one liveliness token per arm,
runs until `stop` is set and always leaves the bus and stops its arms gracefully."""
from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
from collections.abc import Callable
from pathlib import Path

import zenoh

from hw.franka.bridge import ArmBridge, run
from hw.franka.drivers import make_driver
from hw.franka.keys import BridgeKeys
from hw.franka.pacing import RobotPaced
from hw.franka.spec import BridgeSpec
from hw.franka.watchdog import Watchdog
from hw.realtime_priority import fifo_priority
from transport.zenoh_config import service_config


class BridgeError(RuntimeError):
    """A bridge that cannot start: the message names the arm, the setting and what to do."""


def _session(endpoints: list[str]) -> zenoh.Session:
    config = service_config(endpoints[0])
    config.insert_json5("listen/endpoints", json.dumps(endpoints))
    try:
        return zenoh.open(config)
    except zenoh.ZError as error:
        raise BridgeError(f"cannot listen on {', '.join(endpoints)} (backend.franka.endpoints): {error}") from None


def _warn(text: str) -> None:
    print(f"warning: {text}", file=sys.stderr, flush=True)


def serve_arm(spec: BridgeSpec, arm: str, stop: threading.Event, ready: Callable[[str], None] = print) -> None:
    """Bridge arm `arm` to its robot at `backend.franka.hosts.<arm>` with the configured driver."""
    spec.index(arm)
    host = spec.franka.hosts.get(arm)
    if not host:
        raise BridgeError(f"arm '{arm}' has no robot address: set backend.franka.hosts.{arm}")
    driver = make_driver(spec.franka.driver(arm), host, spec.control, realtime=spec.franka.realtime == "enforce")
    info = driver.start()
    try:
        with _session([spec.endpoint(arm)]) as session:
            bridge = ArmBridge(arm, driver, info, Watchdog(spec.guards()), session, BridgeKeys(spec.franka.prefix),
                               spec.franka.request_timeout_s)
            ready(f"robot bridge '{arm}' ready on {spec.endpoint(arm)} ({info.driver} -> {host})")
            try:
                with fifo_priority(spec.control.realtime_priority, _warn):
                    run([bridge], RobotPaced(1.0 / spec.control.rate_hz, driver.time), stop)
            finally:
                bridge.close()
    finally:
        driver.stop()


def serve_twin(spec: BridgeSpec, stop: threading.Event, ready: Callable[[str], None] = print) -> None:
    """Every arm's bridge over one Drake plant (hw/franka/twin.py)."""
    from hw.franka.twin import TwinRig
    from hw.sim.backend import SimBackend

    pieces = None
    if spec.scene.object is not None:
        from objects import load_asset

        pieces = list(load_asset(spec.scene.object).pieces)
    sim = SimBackend(spec.sim, spec.arms, spec.control, spec.scene, seed=spec.seed, pieces=pieces)
    sim.start()
    keys = BridgeKeys(spec.franka.prefix)
    rig = TwinRig(sim, 1.0 / spec.control.rate_hz, spec.franka.request_timeout_s)
    endpoints = [spec.endpoint(arm) for arm in spec.arm_names]
    with _session(endpoints) as session:
        bridges = []
        try:
            for arm in spec.arm_names:
                driver = rig.driver(arm)
                bridges.append(ArmBridge(arm, driver, driver.start(), Watchdog(spec.guards()), session, keys,
                                         spec.franka.request_timeout_s))
            rig.serve_cameras(session, keys)
            ready(f"robot twin ready on {', '.join(endpoints)} (arms {', '.join(spec.arm_names)})")
            # time-shared: the twin's plant steps in its loop and would take a core from Zenoh's own threads
            run(bridges, rig.pacer, stop, between=rig.between_ticks)
        finally:
            for bridge in bridges:
                bridge.close()
            rig.close()


def run_process(spec: BridgeSpec, arm: str | None) -> int:
    """A bridge process until SIGTERM/SIGINT: arm `arm`'s, or (None) the twin's; its exit code."""
    stop = threading.Event()
    for signum in (signal.SIGTERM, signal.SIGINT):
        signal.signal(signum, lambda *_: stop.set())
    say = lambda line: print(line, flush=True)  # noqa: E731
    try:
        if arm is None:
            serve_twin(spec, stop, say)
        else:
            serve_arm(spec, arm, stop, say)
    except (BridgeError, KeyError) as error:
        print(f"error: {error}", file=sys.stderr, flush=True)
        return 2
    return 0


def main(argv: list[str] | None = None) -> int:
    """`python -m hw.franka.serve SPEC.json [--arm NAME]`: how the runtime starts the twin (a spec the
    backend wrote from the validated config); operators use `runtime serve robot robot.yaml --arm NAME`."""
    parser = argparse.ArgumentParser(prog="python -m hw.franka.serve")
    parser.add_argument("spec", type=Path, help="a BridgeSpec as JSON")
    parser.add_argument("--arm", default=None, help="bridge this arm to its robot (default: the sim twin)")
    args = parser.parse_args(argv)
    return run_process(BridgeSpec.model_validate_json(args.spec.read_text()), args.arm)


if __name__ == "__main__":
    sys.exit(main())
