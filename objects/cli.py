"""`runtime objects build|add|list|show|sheet`: build the benchmark, add your own mesh, list what is built,
picture one asset or one instance of every category.

Run standalone as `python -m objects.cli ...`; the runtime CLI calls `add_subcommands`."""
from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import sys
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

from pydantic import ValidationError
from tqdm import tqdm

from objects.build import DEFAULT_CACHE_DIR, load_asset
from objects.cache import read_record
from objects.categories import CATEGORIES
from objects.check import check_object
from objects.errors import ObjectError
from objects.loaders import piece_files_in
from objects.spec import ObjectSpec
from objects.split import SPLITS


def add_subcommands(subparsers: argparse._SubParsersAction) -> None:
    objects = subparsers.add_parser("objects", help="fractured-object benchmark assets")
    objects.set_defaults(func=run)  # the runtime CLI dispatches through args.func
    sub = objects.add_subparsers(dest="objects_command", required=True)

    build = sub.add_parser("build", help="build (or find in the cache) N instances of each category")
    build.add_argument("--categories", nargs="+", default=list(CATEGORIES), metavar="CATEGORY", help="default: all 15")
    build.add_argument("--instances", type=int, default=5, help="instances per category (default 5)")
    build.add_argument("--first-instance", type=int, default=0)
    build.add_argument("--pieces", type=int, default=2)
    build.add_argument("--seed", type=int, default=0)
    build.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="parallel worker processes")
    build.add_argument("--cache-dir", type=Path, default=DEFAULT_CACHE_DIR)
    build.set_defaults(objects_func=_build)

    add = sub.add_parser("add", help="your own mesh (or a folder of piece files) as an asset: checked, repaired, "
                         "fractured, decomposed, cached")
    add.add_argument("file", type=Path, help="OBJ, STL, PLY, GLB, OFF; or a folder of piece files (Breaking Bad's "
                     "fractured_<k>/piece_<i>.obj, or any mesh files), already broken")
    add.add_argument("--name", help="the asset's name (default: the file's stem)")
    size = add.add_mutually_exclusive_group()
    size.add_argument("--scale", type=float, help="file units to metres, e.g. 0.001 for millimetres (default 1)")
    size.add_argument("--size-m", type=float, help="scale it so its longest bounding-box side is this many metres")
    add.add_argument("--pieces", type=int, help="how many pieces to break a whole mesh into (default 2)")
    add.add_argument("--seed", type=int, default=0, help="the fracture's seed")
    add.add_argument("--cache-dir", type=Path, default=DEFAULT_CACHE_DIR)
    add.set_defaults(objects_func=_add)

    listing = sub.add_parser("list", help="list the built assets by split")
    listing.add_argument("--cache-dir", type=Path, default=DEFAULT_CACHE_DIR)
    listing.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    listing.set_defaults(objects_func=_list)

    show = sub.add_parser("show", help="write a Rerun recording and a PNG of one built asset")
    show.add_argument("id", help="asset id as printed by `list`, e.g. Mug-0003-s0-p2")
    show.add_argument("--cache-dir", type=Path, default=DEFAULT_CACHE_DIR)
    show.add_argument("--out", type=Path, default=Path("runs/objects"), help="output folder")
    show.add_argument("--directions", type=int, default=300, help="disassembly directions to sample")
    show.set_defaults(objects_func=_show)

    sheet = sub.add_parser("sheet", help="a contact sheet PNG: one instance per category, pieces in colours")
    sheet.add_argument("--out", type=Path, default=Path("docs/contact_sheet.png"))
    sheet.add_argument("--instance", type=int, default=0)
    sheet.add_argument("--pieces", type=int, default=2)
    sheet.add_argument("--seed", type=int, default=0)
    sheet.add_argument("--cache-dir", type=Path, default=DEFAULT_CACHE_DIR)
    sheet.set_defaults(objects_func=_sheet)


def _build_one(spec: dict, cache_dir: Path) -> str:
    return load_asset(ObjectSpec(**spec), cache_dir).id


def _build(args: argparse.Namespace) -> int:
    unknown = [c for c in args.categories if c not in CATEGORIES]
    if unknown:
        raise ObjectError(f"unknown categories {', '.join(unknown)}; known categories: {', '.join(CATEGORIES)}")
    specs = [dict(category=c, instance=i, seed=args.seed, pieces=args.pieces)
             for c in args.categories for i in range(args.first_instance, args.first_instance + args.instances)]
    failures: list[str] = []

    def report(spec: dict, error: Exception) -> None:  # one failed instance must not stop the batch
        failures.append(f"{spec['category']} instance {spec['instance']}: {error}")
        tqdm.write(f"FAILED {failures[-1]}", file=sys.stderr)

    progress = tqdm(total=len(specs), desc="objects", unit="asset")
    if args.jobs <= 1:
        for spec in specs:
            try:
                _build_one(spec, args.cache_dir)
            except Exception as error:
                report(spec, error)
            progress.update()
    else:
        # spawn, not fork: coacd's OpenMP threads in this process would deadlock a forked child
        with ProcessPoolExecutor(max_workers=args.jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
            futures = {pool.submit(_build_one, spec, args.cache_dir): spec for spec in specs}
            for future in as_completed(futures):
                try:
                    future.result()
                except Exception as error:
                    report(futures[future], error)
                progress.update()
    progress.close()
    print(f"built {len(specs) - len(failures)} of {len(specs)} assets in {args.cache_dir}")
    for failure in failures:
        print(f"  failed: {failure}", file=sys.stderr)
    return 1 if failures else 0


def _add(args: argparse.Namespace) -> int:
    fields = {k: v for k, v in (("name", args.name), ("scale", args.scale), ("size_m", args.size_m),
                                ("pieces", args.pieces)) if v is not None}
    if args.file.is_dir():
        source = {"piece_files": piece_files_in(args.file)}
    else:
        source = {"file": args.file.expanduser().resolve()}
    try:
        spec = ObjectSpec(**source, **fields, seed=args.seed)
    except ValidationError as error:
        problems = [f"{'.'.join(map(str, e['loc'])) or args.file}: {e['msg'].removeprefix('Value error, ')}"
                    for e in error.errors()]
        raise ObjectError("; ".join(problems)) from None
    check_object(spec, args.cache_dir)  # a bad file's error as `runtime check` words it, before any build
    asset = load_asset(spec, args.cache_dir)
    for report in read_record(asset.directory)["repair"]:
        print(f"{report['file']}: {report['summary']}")
    masses = ", ".join(f"{p.mass * 1000:.0f} g" for p in asset.pieces)
    print(f"added {asset.id} ({len(asset.pieces)} pieces: {masses}) to {args.cache_dir}")
    config = {k: (str(v) if isinstance(v, Path) else [str(p) for p in v] if isinstance(v, list) else v)
              for k, v in {**source, **fields, "seed": args.seed}.items()}
    print(f"use it: --set 'scene.object={json.dumps(config)}' (or that mapping as scene.object in robot.yaml)")
    return 0


def built_records(cache_dir: Path) -> list[tuple[Path, dict]]:
    return sorted(((p.parent, read_record(p.parent)) for p in Path(cache_dir).glob("*/*/record.json")),
                  key=lambda item: item[1]["id"])


def _list(args: argparse.Namespace) -> int:
    by_split: dict[str, list[dict]] = {s: [] for s in SPLITS}
    for _, record in built_records(args.cache_dir):
        by_split.setdefault(record["split"], []).append(record)
    if args.json:
        print(json.dumps({s: [r["id"] for r in rs] for s, rs in by_split.items()}, indent=1))
        return 0
    for split, records in by_split.items():
        print(f"{split}: {len(records)}")
        for r in records:
            masses = ", ".join(f"{p['mass'] * 1000:.0f} g" for p in r["pieces"])
            own = f"  {r['category']} from {r['source']}" if r["split"] == "external" else ""
            print(f"  {r['id']:28s} {len(r['pieces'])} pieces ({masses}){own}")
    return 0


def _show(args: argparse.Namespace) -> int:
    from objects.disassembly import feasible_directions
    from objects.recording import write_recording
    from objects.render import picture
    from objects.store import record_from_entry

    matches = [entry for entry, record in built_records(args.cache_dir) if record["id"] == args.id]
    if not matches:
        raise ObjectError(f"no built asset with id {args.id!r} in {args.cache_dir}; see `objects list`")
    asset = record_from_entry(max(matches, key=lambda e: (e / "record.json").stat().st_mtime))
    gt = feasible_directions(asset, moving=1, n_dirs=args.directions)
    out = args.out / asset.id
    out.mkdir(parents=True, exist_ok=True)
    rrd = write_recording(asset, out / f"{asset.id}.rrd", gt)
    png = picture(asset, out / f"{asset.id}.png", gt.feasible_directions)
    print(json.dumps({"id": asset.id, "recording": str(rrd), "picture": str(png), "feasible_fraction": gt.fraction}))
    return 0


def _sheet(args: argparse.Namespace) -> int:
    from objects.render import contact_sheet

    assets = [load_asset(ObjectSpec(category=c, instance=args.instance, seed=args.seed, pieces=args.pieces), args.cache_dir)
              for c in tqdm(CATEGORIES, desc="objects", unit="asset")]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    print(contact_sheet(assets, args.out))
    return 0


def run(args: argparse.Namespace) -> int:
    try:
        return args.objects_func(args)
    except ObjectError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m objects.cli")
    add_subcommands(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["objects", *(argv if argv is not None else sys.argv[1:])])
    return args.func(args)


if __name__ == "__main__":
    raise SystemExit(main())
