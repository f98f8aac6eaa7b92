"""`runtime review RUN_DIR|file.rrd [--json] [--frames DIR] [--open] [--screenshot PNG]` and
`runtime review --compare RUN_A RUN_B`. Exit codes: 0 reviewed, 2 an unreadable recording or bad usage."""
from __future__ import annotations

import json
import sys
from pathlib import Path

from runtime.review.recording import RecordingError, load_run

EXIT_OK, EXIT_UNREADABLE = 0, 2


def cmd_review(args) -> int:
    try:
        if args.compare:
            return _compare(args)
        if not args.runs or len(args.runs) != 1:
            print("error: runtime review takes one run folder or .rrd (two with --compare)", file=sys.stderr)
            return EXIT_UNREADABLE
        run = load_run(args.runs[0])
    except RecordingError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_UNREADABLE
    from runtime.review.analysis import review

    r = review(run)
    out = r.to_dict()
    if args.frames is not None:
        from runtime.review.frames import write_frames

        out["frames"] = [str(p) for p in write_frames(run, r, args.frames)]
    if args.json:
        print(json.dumps(out, indent=2, default=str))
    else:
        from runtime.review.layout import render

        print(render(r))
        if args.frames is not None:
            print(f"\nframes: {len(out['frames'])} PNGs in {args.frames}")
    if args.open:
        from runtime.review.viewer import open_viewer

        print(open_viewer(run, r), file=sys.stderr if args.json else sys.stdout)
    if args.screenshot is not None:
        from runtime.review.viewer import screenshot

        try:
            shot = screenshot(run, r, args.screenshot)
        except RuntimeError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 1
        print(f"screenshot of the viewer at the failure: {shot}", file=sys.stderr if args.json else sys.stdout)
    return EXIT_OK


def _compare(args) -> int:
    if len(args.runs) != 2:
        print("error: --compare takes two runs: RUN_A RUN_B", file=sys.stderr)
        return EXIT_UNREADABLE
    from runtime.review.compare import compare, render

    result = compare(load_run(args.runs[0]), load_run(args.runs[1]))
    print(json.dumps(result, indent=2) if args.json else render(result))
    return EXIT_OK


def add_subcommands(sub) -> None:
    p = sub.add_parser("review", help="why a run failed: outcome, timeline, evidence; key frames; the viewer at the failure")
    p.add_argument("runs", nargs="+", type=Path, metavar="RUN", help="a run folder or its .rrd (two with --compare)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--frames", type=Path, default=None, metavar="DIR",
                   help="write PNGs of the camera at each phase boundary and at the failure")
    p.add_argument("--open", action="store_true", help="open the Rerun viewer with a blueprint made for the failure")
    p.add_argument("--screenshot", type=Path, default=None, metavar="PNG",
                   help="a PNG of what --open shows, from a headless viewer (needs software Vulkan)")
    p.add_argument("--compare", action="store_true",
                   help="two runs: the first differing transition and when the joint traces diverge")
    p.set_defaults(func=cmd_review)
