"""`runtime serve perception|affordance robot.yaml [--recording-id ID] [--rrd PATH]`, plugged into the
runtime CLI (runtime/cli.py looks for `add_subcommands` here)."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from runtime.services.config import SERVICE_NAMES


def _cmd_serve(args: argparse.Namespace) -> int:
    from runtime.services.serve import ServeError, serve

    try:
        return serve(args.kind, args.config, args.recording_id, args.rrd)
    except ServeError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2


def add_subcommands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("serve", help="run the perception or the affordance (inference) service")
    p.add_argument("kind", choices=SERVICE_NAMES)
    p.add_argument("config", type=Path, help="the robot.yaml whose `services:` section configures it")
    p.add_argument("--recording-id", default=None, help="join this run's recording (same Rerun recording id)")
    p.add_argument("--rrd", type=Path, default=None, help="write what the service produced to this .rrd")
    p.set_defaults(func=_cmd_serve)
