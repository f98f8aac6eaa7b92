"""`runtime serve perception|affordance robot.yaml [--recording-id ID] [--rrd PATH]`: the command (plugged
into the runtime CLI by `add_subcommands`), also run as `python -m runtime.services.serve ...`, which is
how `launch: auto` starts the services. The service itself runs in runtime/services/process.py, imported
only when a service starts so that the other commands do not load it."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from runtime.services.config import SERVICE_NAMES


def _cmd_serve(args: argparse.Namespace) -> int:
    if args.kind == "robot":
        return _serve_robot(args)
    from runtime.services.process import ServeError, serve

    try:
        return serve(args.kind, args.config, args.recording_id, args.rrd)
    except ServeError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2


def _serve_robot(args: argparse.Namespace) -> int:
    """A robot bridge (hw/franka): arm `--arm`'s on its robot PC, or every arm's sim twin."""
    from hw.franka.serve import run_process
    from hw.franka.spec import BridgeSpec
    from runtime.config import ConfigError, load_config

    try:
        cfg = load_config(args.config)
    except ConfigError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    return run_process(BridgeSpec.of(cfg), args.arm)


def add_subcommands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("serve", help="run the perception or the affordance (inference) service, or a robot bridge")
    p.add_argument("kind", choices=(*SERVICE_NAMES, "robot"))
    p.add_argument("config", type=Path, help="the robot.yaml whose `services:` section configures it")
    p.add_argument("--recording-id", default=None, help="join this run's recording (same Rerun recording id)")
    p.add_argument("--rrd", type=Path, default=None, help="write what the service produced to this .rrd")
    p.add_argument("--arm", default=None, help="robot: bridge this arm to its robot (without it: the sim twin)")
    p.set_defaults(func=_cmd_serve)


def main(argv: list[str] | None = None) -> int:
    """`python -m runtime.services.serve ...`: the same command as `runtime serve ...`."""
    parser = argparse.ArgumentParser(prog="runtime")
    add_subcommands(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["serve", *(sys.argv[1:] if argv is None else argv)])
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
