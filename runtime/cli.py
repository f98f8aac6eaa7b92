"""`runtime`: the one entry point.

  runtime run robot.yaml [--out DIR] [--set a.b=value ...]   one episode; writes recording.rrd + verdict.json
  runtime check robot.yaml [--set ...] [--hardware]         validate the config (--hardware: and the robots), move nothing
  runtime serve perception|affordance robot.yaml            run a service (see runtime/services)
  runtime serve robot robot.yaml [--arm NAME]               an arm's robot bridge, or (no --arm) the sim twin
  runtime robot recover robot.yaml --arm NAME               clear an arm's faults (hw/franka)
  runtime objects build|add|list|show ...                   the fractured-object benchmark; add: your own mesh
  runtime train disassembly|affordance --data DIR           train the networks
  runtime eval robot.yaml --episodes N --split SPLIT        seeded episodes over a split, success table
  runtime collect robot.yaml --episodes N --out DIR         seeded episodes over the training split -> records
  runtime review RUN_DIR [--json] [--frames DIR] [--open]   why a run failed (--compare RUN_A RUN_B)

Exit codes: 0 success, 1 the episode failed or errored, 2 bad configuration or usage, 130 interrupted."""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from runtime.config import ConfigError, load_config

EXIT_OK, EXIT_FAILED, EXIT_CONFIG, EXIT_INTERRUPTED = 0, 1, 2, 130


def _config_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("config", type=Path, help="the robot/scenario YAML, e.g. robot.yaml")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="PATH=VALUE",
                   help="override a config field, e.g. --set controller.rate_hz=250 (repeatable)")


def _load(args) -> object:
    try:
        return load_config(args.config, args.overrides)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        raise SystemExit(EXIT_CONFIG) from None


def cmd_check(args) -> int:
    cfg = _load(args)
    states = " -> ".join(cfg.task.states)
    print(f"{args.config}: OK (backend {cfg.backend.kind}, arms {', '.join(cfg.arm_names)}, states {states})")
    if not args.hardware:
        return EXIT_OK
    if cfg.backend.kind != "franka":
        print("error: --hardware checks real robots: set backend.kind: franka", file=sys.stderr)
        return EXIT_CONFIG
    from hw.franka.preflight import preflight
    from hw.franka.spec import BridgeSpec

    return EXIT_OK if preflight(BridgeSpec.of(cfg), print) else EXIT_CONFIG


def _load_bridge_spec(args):
    from hw.franka.spec import BridgeSpec

    return BridgeSpec.of(_load(args))


def cmd_run(args) -> int:
    cfg = _load(args)
    from runtime.episode import run_episode
    from runtime.stop import StopFlag

    out = args.out or Path(cfg.recording.out_dir)
    stop = StopFlag()
    stop.install()
    print(f"running {args.config} (seed {cfg.seed}, backend {cfg.backend.kind}, clock {cfg.clock}); "
          "Ctrl-C stops it", flush=True)
    result = run_episode(cfg, out, stop=stop, progress=lambda line: print(line, flush=True))
    v = result.verdict
    if v.delta_p_m is not None:
        print(f"object {'ASSEMBLED' if v.success_paper else 'NOT assembled'} (paper's metric; strictly: "
              f"{'yes' if v.success_strict else 'no'}): {v.delta_p_m * 100:.1f} cm / {v.delta_q_deg:.1f} deg apart")
    print(f"task {v.status}: {v.reason}" + (f" (state {v.failed_state})" if v.failed_state else ""))
    if v.delta_p_m is not None:
        yes = {True: "yes", False: "no", None: "-"}
        print(f"  assembly: delta_p {v.delta_p_m * 100:.1f} cm, delta_q {v.delta_q_deg:.1f} deg; assembled by the "
              f"paper's metric: {yes[v.success_paper]}, strictly: {yes[v.success_strict]}"
              + (f"; bad contacts: {', '.join(v.bad_contacts)}" if v.bad_contacts else ""))
    print(f"  sim time {v.sim_time:.2f} s, wall {v.wall_time:.2f} s")
    if result.rrd:
        viewer = Path(sys.executable).parent / "rerun"  # the viewer installed beside this Python
        print(f"  recording: {result.rrd}   (view: {viewer if viewer.exists() else 'rerun'} {result.rrd})")
    print(f"  verdict:   {result.run_dir / 'verdict.json'}")
    return {"succeeded": EXIT_OK, "interrupted": EXIT_INTERRUPTED}.get(v.status, EXIT_FAILED)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="runtime", description="Bimanual geometric assembly runtime")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("run", help="run one episode")
    _config_args(p)
    p.add_argument("--out", type=Path, default=None, help="output folder (default: recording.out_dir)")
    p.set_defaults(func=cmd_run)
    p = sub.add_parser("check", help="validate a config without running")
    _config_args(p)
    p.add_argument("--hardware", action="store_true",
                   help="also connect to every robot bridge and camera and report what is wrong (moves nothing)")
    p.set_defaults(func=cmd_check)
    _package_subcommands(sub)
    return parser


def _package_subcommands(sub) -> None:
    """Subcommands that live with the packages that own them."""
    from hw.franka.cli import add_subcommands as robot_commands
    from models.cli import add_subcommands as models_commands
    from objects.cli import add_subcommands as objects_commands
    from runtime.collect.cli import add_subcommands as collect_commands
    from runtime.evaluate import add_subcommands as eval_commands
    from runtime.review.cli import add_subcommands as review_commands
    from runtime.services.serve import add_subcommands as serve_commands

    for add in (serve_commands, objects_commands, models_commands, eval_commands, collect_commands, review_commands):
        add(sub)
    robot_commands(sub, _load_bridge_spec, _config_args)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except KeyboardInterrupt:
        return EXIT_INTERRUPTED


def entry() -> None:
    """The `runtime` command: `main`, then a prompt exit. Everything that must reach the disk (recording,
    verdict, services' logs) is closed by the time a command returns; letting the interpreter tear down
    torch, Drake and VTK afterwards takes another 1-3 s, which would make a stop signal slow to answer."""
    code = main()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


if __name__ == "__main__":
    entry()
