"""Runs in franky-sim's own venv (tests/hw/franka/emulators.py), not the project's: one MuJoCo scene with
one FR3 per arm, each served with the FR3's FCI protocol (robot 1337, gripper 1338) on a loopback address
of its own, at 1 kHz. Prints one JSON line `{"hosts": [...]}` once every arm listens; SIGTERM stops it.

    python franky_sim_server.py --arms 2 --q0 '[[...], [...]]' --width0 0.08 --first 127.77.1.1
"""
from __future__ import annotations

import argparse
import ipaddress
import json
import signal
import sys


def candidates(first: str, count: int = 4096):
    """Loopback addresses from `first` on (another test run may hold the first ones)."""
    start = ipaddress.IPv4Address(first)
    for i in range(count):
        address = start + i
        if address.is_loopback and str(address) != "127.255.255.255":
            yield str(address)


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--arms", type=int, default=2)
    parser.add_argument("--q0", required=True, help="JSON: one 7-vector per arm")
    parser.add_argument("--width0", type=float, default=0.08)
    parser.add_argument("--first", default="127.77.0.1", help="the first loopback address to try")
    parser.add_argument("--spacing", type=float, default=1.2, help="m between the arms' bases (no contact)")
    args = parser.parse_args()

    import franky_sim
    from franky_sim.mujoco_simulator import MujocoSimulator

    q0 = json.loads(args.q0)
    with MujocoSimulator(enable_visualization=False) as sim:
        robots = [sim.add_robot(initial_q=q0[i], initial_hand_width=args.width0,
                                position=(0.0, args.spacing * i, 0.0)) for i in range(args.arms)]
        with franky_sim.SimulationServer(sim, hostname_candidates=candidates(args.first)) as server:
            def stop(*_):
                server.running = False

            signal.signal(signal.SIGTERM, stop)
            signal.signal(signal.SIGINT, stop)
            print(json.dumps({"hosts": [robot.hostname for robot in robots]}), flush=True)
            server.run_forever()
    return 0


if __name__ == "__main__":
    sys.exit(main())
