"""Runs in franka-sim's own venv (tests/hw/franka/emulators.py), not the project's: one FR3 with the real
FCI's reflexes (`--enforce-comm-constraints --enforce-motion-limits`), robot 1337 and gripper 1338 on one
loopback address (its own `run-franka-sim-server` binds every interface: this binds only `--host`).
Prints `ready <host>` once the physics steps and the FCI accepts; SIGTERM stops it.

    FR3_MJCF=.../fr3.xml python franka_sim_server.py --host 127.78.0.1
"""
from __future__ import annotations

import argparse
import logging
import signal
import sys


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--host", required=True, help="a loopback address of its own (the FCI ports are fixed)")
    parser.add_argument("--no-comm-constraints", action="store_true",
                        help="do not abort on lost cycles (an arm the test does not stall, on a loaded machine)")
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING, format="%(asctime)s %(levelname)s %(name)s: %(message)s")

    from franka_sim import FrankaSimServer

    server = FrankaSimServer(host=args.host, enforce_comm_constraints=not args.no_comm_constraints, enforce_motion_limits=True)
    steps = server.physics_sim.start

    def start_stepping(*a, **kw):  # called once the model is built and the FCI's accept loop runs
        print(f"ready {args.host}", flush=True)
        return steps(*a, **kw)

    server.physics_sim.start = start_stepping

    def interrupt(*_):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, interrupt)
    try:
        server.start()
    except KeyboardInterrupt:
        pass
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        server.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())
