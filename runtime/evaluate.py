"""`runtime eval robot.yaml --episodes N --split novel_instances|novel_categories|train [--out DIR]`:
N seeded episodes spread over the split's categories (only its bottles for the cap task; round robin; instance k
of a category is its k-th instance in the split), run in worker processes (spawn; each builds its own backend)
or, with `--ray ADDRESS|auto|local`, as Ray tasks (runtime/episode_pool.py), with a progress bar.
Prints a per-category table of both success metrics (like the paper's Table 1) and a per-phase failure
breakdown; writes `results.json` ({"episodes": [...], "summary": ...}), `results.csv` and `report.html`
(runtime/review/report.py)."""
from __future__ import annotations

import csv
import json
import os
import time
from collections import Counter, defaultdict
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

from runtime.eval_folder import EvalFolder, EvalMismatch, eval_identity
from runtime.review.report import wilson, write_report

SPLIT_CHOICES = ("novel_instances", "novel_categories", "train")
CSV_FIELDS = ["seed", "category", "instance", "status", "failed_state", "failed_phase", "reason", "delta_p_m",
              "delta_q_deg", "bad_contacts", "success_paper", "success_strict", "sim_time", "wall_time", "run_dir"]


@dataclass(frozen=True)
class EpisodeSpec:
    seed: int
    category: str
    instance: int


def episode_specs(split: str, episodes: int, base_seed: int = 0, variant: str = "fractured") -> list[EpisodeSpec]:
    """The split's categories in turn; for the cap task (objects variant `bottle_cap`) only its bottles."""
    from objects.categories import BOTTLE_CATEGORIES, NOVEL_CATEGORIES, TRAIN_CATEGORIES
    from objects.split import instances_in_split

    categories = NOVEL_CATEGORIES if split == "novel_categories" else TRAIN_CATEGORIES
    if variant == "bottle_cap":
        categories = tuple(c for c in categories if c in BOTTLE_CATEGORIES)
    per_category = -(-episodes // len(categories))
    instances = {c: instances_in_split(c, split, per_category) for c in categories}
    specs = []
    for k in range(episodes):
        category = categories[k % len(categories)]
        specs.append(EpisodeSpec(base_seed + k, category, instances[category][k // len(categories)]))
    return specs


def _own_services(seed: int) -> list[str]:
    """A key prefix and loopback ports of this episode's own (ports 20000-59999, two per episode)."""
    base = 20000 + (2 * seed) % 40000
    return [f"services.prefix=eval_{os.getpid()}_{seed}",
            f"services.perception.endpoint=tcp/127.0.0.1:{base}",
            f"services.affordance.endpoint=tcp/127.0.0.1:{base + 1}"]


# An evaluation's episodes are recorded for review at a reduced rate unless the command line says otherwise
# (`--set recording.enabled=false` turns it off, `--set recording.scene_hz=30` puts a rate back): the 3D scene
# at 10 Hz, a colour image every 2 s at half scale, every frame perception took, the joints every tick.
REVIEW_RECORDING = ["recording.scene_hz=10", "recording.camera_hz=0.5", "recording.camera_scale=0.5"]


def episode_config(config_path: str, overrides: list[str], spec: EpisodeSpec):
    """The config of the episode `spec`: the file, the evaluation's recording rates, the overrides, then the
    spec's seed and object."""
    from runtime.config import load_config

    episode = [f"seed={spec.seed}", f"scene.placement_seed={spec.seed}", f"scene.object.category={spec.category}",
               f"scene.object.instance={spec.instance}"]
    cfg = load_config(config_path, [*REVIEW_RECORDING, *overrides, *episode])
    if cfg.services.launch == "auto":  # parallel episodes each start their own services: keep them apart
        cfg = load_config(config_path, [*REVIEW_RECORDING, *overrides, *episode, *_own_services(spec.seed)])
    return cfg


def _run_one(job: tuple[str, list[str], EpisodeSpec, str]) -> dict:
    """Worker: one episode of `spec` with the config at `config_path` (+ overrides)."""
    config_path, overrides, spec, out_dir = job
    from runtime.episode import run_episode

    cfg = episode_config(config_path, overrides, spec)
    t0 = time.perf_counter()
    try:
        v = run_episode(cfg, Path(out_dir)).verdict
        row = {"status": v.status, "failed_state": v.failed_state, "failed_phase": v.failed_phase,
               "reason": v.reason, "delta_p_m": v.delta_p_m, "delta_q_deg": v.delta_q_deg,
               "bad_contacts": v.bad_contacts, "success_paper": bool(v.success_paper),
               "success_strict": bool(v.success_strict), "sim_time": v.sim_time, "run_dir": v.run_dir}
    except Exception as exc:  # noqa: BLE001 - one broken episode must not end the evaluation
        row = {"status": "error", "failed_state": None, "failed_phase": None, "reason": f"{type(exc).__name__}: {exc}",
               "delta_p_m": None, "delta_q_deg": None, "bad_contacts": [], "success_paper": False,
               "success_strict": False, "sim_time": 0.0, "run_dir": ""}
    return {"seed": spec.seed, "category": spec.category, "instance": spec.instance, **row,
            "wall_time": time.perf_counter() - t0}


def summarise(rows: list[dict]) -> dict:
    by_category: dict[str, list[dict]] = defaultdict(list)
    for r in rows:
        by_category[r["category"]].append(r)

    def rates(group: list[dict]) -> dict:
        n = len(group)
        return {"episodes": n, "success_paper": sum(r["success_paper"] for r in group) / n if n else 0.0,
                "success_strict": sum(r["success_strict"] for r in group) / n if n else 0.0,
                "succeeded": sum(r["status"] == "succeeded" for r in group), "failed_phases": failures(group)}

    walls = sorted(r["wall_time"] for r in rows)
    intervals = {metric: wilson(sum(bool(r[metric]) for r in rows), len(rows))
                 for metric in ("success_paper", "success_strict")}
    return {"overall": rates(rows), "categories": {c: rates(g) for c, g in sorted(by_category.items())},
            "failed_phases": failures(rows), "intervals_95": {k: list(v) for k, v in intervals.items()},
            "assembled_but_failed": assembled_but_failed(rows),
            "wall_time_median_s": walls[len(walls) // 2] if walls else None}


def failures(rows: list[dict]) -> dict[str, int]:
    """Episodes that did not succeed (by the task's criterion), by the phase that failed them; one without a
    phase (an error before any state ran) counts under its status. With the successes they add up to all."""
    return dict(Counter(r["failed_phase"] or r["status"] for r in rows if r["status"] != "succeeded"))


def assembled_but_failed(rows: list[dict]) -> dict[str, list[int]]:
    """metric -> the seeds of the episodes that count as assembled by it although the run did not succeed (the
    pieces mated, but the episode ran out of `task.max_sim_time_s` or a skill failed after): the metrics are
    read from the poses at the end, the status from how the run ended, so the rates and the successes differ
    by these."""
    return {metric: [r["seed"] for r in rows if r[metric] and r["status"] != "succeeded"]
            for metric in ("success_paper", "success_strict")}


def format_table(summary: dict) -> str:
    lines = [f"{'category':<18}{'episodes':>9}{'paper':>9}{'strict':>9}{'succeeded':>11}  failed by phase", "-" * 80]
    for name, r in [*summary["categories"].items(), ("ALL", summary["overall"])]:
        if name == "ALL":
            lines.append("-" * 80)
        failed = ", ".join(f"{k} {v}" for k, v in sorted(r["failed_phases"].items())) or "-"
        lines.append(f"{name:<18}{r['episodes']:>9}{100 * r['success_paper']:>8.1f}%{100 * r['success_strict']:>8.1f}%"
                     f"{r['succeeded']:>11}  {failed}")
    if "intervals_95" in summary:
        ci = {k: f"{100 * lo:.1f}-{100 * hi:.1f}%" for k, (lo, hi) in summary["intervals_95"].items()}
        lines.append(f"95 % interval of ALL (Wilson): paper {ci['success_paper']}, strict {ci['success_strict']}")
    lines.append("")
    lines.append("failures by phase: " + (", ".join(f"{k}: {v}" for k, v in sorted(summary["failed_phases"].items()))
                                         or "none"))
    unfinished = summary.get("assembled_but_failed", {})
    for metric, name in (("success_paper", "the paper's metric"), ("success_strict", "the strict metric")):
        if seeds := unfinished.get(metric):
            lines.append(f"of the failures, assembled by {name} when the run ended: {len(seeds)} "
                         f"(seed{'s' if len(seeds) > 1 else ''} {', '.join(map(str, seeds))}): counted in its rate, "
                         "not in 'succeeded'")
    if summary.get("episodes_per_hour"):
        workers = summary["workers"] or "the Ray cluster's"
        earlier = f"; {summary['resumed']} episodes from an earlier run" if summary.get("resumed") else ""
        lines.append(f"throughput: {summary['episodes_per_hour']:.0f} episodes/h with {workers} worker(s) "
                     f"({summary['eval_wall_s']:.0f} s in all{earlier}; episode wall time median "
                     f"{summary['wall_time_median_s']:.1f} s)")
    return "\n".join(lines)


def write_results(out: Path, rows: list[dict], summary: dict) -> None:
    out.mkdir(parents=True, exist_ok=True)
    tmp = out / "results.json.tmp"
    tmp.write_text(json.dumps({"episodes": rows, "summary": summary}, indent=2))
    tmp.replace(out / "results.json")
    with open(out / "results.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=CSV_FIELDS, extrasaction="ignore")
        writer.writeheader()
        for r in rows:
            writer.writerow({**r, "bad_contacts": ";".join(r["bad_contacts"])})


def evaluate(config: Path, overrides: list[str], split: str, episodes: int, out: Path,
             workers: int | None = None, ray_address: str | None = None) -> tuple[list[dict], dict]:
    """The split's first `episodes` episodes into `out`, skipping those it holds already (runtime/eval_folder.py;
    raises EvalMismatch for a folder of another evaluation)."""
    from tqdm import tqdm

    from runtime.config import load_config
    from runtime.episode_pool import default_workers, run_unordered

    scene_object = load_config(config, overrides).scene.object  # a motion-only config has none: it gets one
    specs = episode_specs(split, episodes, variant=scene_object.variant if scene_object else "fractured")
    with EvalFolder(out) as folder:
        held = folder.open(eval_identity(config, overrides, split))
        rows = [_held_row(held[s.seed], s, out) for s in specs if s.seed in held]
        todo = [s for s in specs if s.seed not in held]
        if rows:
            print(f"eval: {len(rows)} of the {len(specs)} episodes are in {out} already; running the other {len(todo)}")
        jobs = [(str(config), list(overrides), s, str(Path(out).resolve() / "episodes")) for s in todo]
        t0 = time.perf_counter()
        results = run_unordered(_run_one, jobs, workers, ray_address)
        for row in tqdm(results, total=len(specs), initial=len(rows), desc=f"eval {split}", unit="ep"):
            folder.commit(row)
            rows.append(row)
        wall_s = time.perf_counter() - t0
    workers = workers or (min(default_workers(), max(1, len(jobs))) if ray_address is None else None)  # None: Ray
    rows.sort(key=lambda r: r["seed"])
    summary = {"split": split, "config": str(config), "overrides": list(overrides), **summarise(rows),
               "workers": workers, "ray": ray_address, "resumed": len(specs) - len(todo), "eval_wall_s": wall_s,
               "episodes_per_hour": len(todo) / wall_s * 3600 if todo else None}
    write_results(out, rows, summary)
    write_report(out, rows, summary)
    return rows, summary


def _held_row(row: dict, spec: EpisodeSpec, out: Path) -> dict:
    if (row["category"], row["instance"]) != (spec.category, spec.instance):
        raise EvalMismatch(f"{out}: seed {spec.seed} there is {row['category']} {row['instance']}, here "
                           f"{spec.category} {spec.instance}: evaluate into another --out")
    return row


def cmd_eval(args) -> int:
    from runtime.config import ConfigError, load_config

    try:
        load_config(args.config, args.overrides)  # a bad config is an error before any worker starts
    except ConfigError as exc:
        print(f"error: {exc}")
        return 2
    if args.episodes < 1:
        print("error: --episodes must be at least 1")
        return 2
    stamp = datetime.now(timezone.utc).strftime("%Y%m%d-%H%M%S")
    out = args.out or Path("runs") / f"eval-{stamp}"
    try:
        _, summary = evaluate(args.config, args.overrides, args.split, args.episodes, out, args.workers, args.ray)
    except EvalMismatch as exc:
        print(f"error: {exc}")
        return 2
    print(format_table(summary))
    print(f"results: {out / 'results.json'}, {out / 'results.csv'}, {out / 'report.html'}")
    return 0


def add_subcommands(sub) -> None:
    p = sub.add_parser("eval", help="run seeded episodes over a split, print the success table")
    p.add_argument("config", type=Path)
    p.add_argument("--episodes", type=int, default=20)
    p.add_argument("--split", choices=SPLIT_CHOICES, default="novel_instances")
    p.add_argument("--out", type=Path, default=None, help="output folder (default runs/eval-<stamp>)")
    p.add_argument("--workers", type=int, default=None,
                   help="episodes at a time (default: the core count; on Ray the cluster's CPUs)")
    add_ray_argument(p)
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="PATH=VALUE")
    p.set_defaults(func=cmd_eval)


def add_ray_argument(p) -> None:
    p.add_argument("--ray", default=None, metavar="ADDRESS",
                   help="run the episodes as Ray tasks: a cluster's address (HEAD:6379), 'auto' (the cluster "
                        "started here with `ray start`), or 'local' (a private loopback instance)")
