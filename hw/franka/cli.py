"""What an operator asks of the bridges from the runtime's machine: `runtime robot recover` (clear an
arm's faults, explicitly) and the `runtime check --hardware` preflight (hw/franka/preflight.py)."""
from __future__ import annotations

import argparse
import sys
from collections.abc import Callable

import zenoh

from hw.franka.keys import BridgeKeys
from hw.franka.messages import decode_reply
from hw.franka.spec import BridgeSpec
from transport.rpc import Client, ServiceError, ServiceTimeoutError, ServiceUnavailableError
from transport.zenoh_config import client_config

SpecLoader = Callable[[argparse.Namespace], BridgeSpec]


def ask(spec: BridgeSpec, arm: str, what: str) -> dict:
    """One query ('recover' or 'info') to arm `arm`'s bridge; raises the transport's errors."""
    keys = BridgeKeys(spec.franka.prefix)
    key = keys.recover(arm) if what == "recover" else keys.info(arm)
    with zenoh.open(client_config([spec.endpoint(arm)])) as session:
        client = Client(session)
        for _ in range(20):  # the session dials the bridge in the background: give it a moment
            try:
                return decode_reply(client.call(key, b"", spec.franka.request_timeout_s))
            except ServiceUnavailableError:
                session.liveliness().get(keys.alive(arm), timeout=0.1)
        return decode_reply(client.call(key, b"", spec.franka.request_timeout_s))


def recover(spec: BridgeSpec, arm: str) -> int:
    try:
        reply = ask(spec, arm, "recover")
    except (ServiceError, ServiceTimeoutError, ServiceUnavailableError) as error:
        print(f"error: arm '{arm}' ({spec.endpoint(arm)}): {error}", file=sys.stderr)
        return 2
    if not reply.get("ok"):
        print(f"arm '{arm}' not recovered: {reply.get('detail')} (mode {reply.get('mode')})", file=sys.stderr)
        return 1
    cleared = ", ".join(reply.get("cleared") or []) or "no faults"
    print(f"arm '{arm}' recovered ({cleared} cleared, mode {reply.get('mode')}); it holds until the runtime streams")
    return 0


def add_subcommands(sub: argparse._SubParsersAction, load: SpecLoader,
                    config_args: Callable[[argparse.ArgumentParser], None]) -> None:
    p = sub.add_parser("robot", help="real arms behind their bridges: recover an arm")
    robot = p.add_subparsers(dest="robot_command", required=True)
    r = robot.add_parser("recover", help="clear an arm's faults after a reflex (never done automatically)")
    config_args(r)
    r.add_argument("--arm", required=True, help="the arm whose bridge recovers its robot")
    r.set_defaults(func=lambda args: recover(load(args), args.arm))
