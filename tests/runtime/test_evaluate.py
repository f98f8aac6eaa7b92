"""`runtime eval` bookkeeping: the split's episodes spread over its categories, the per-category table of
both metrics with the per-phase failure breakdown, and results.json / results.csv with one row per episode."""
from __future__ import annotations

import csv
import json

import pytest

from objects.categories import BOTTLE_CATEGORIES, NOVEL_CATEGORIES, TRAIN_CATEGORIES
from objects.split import split_of
from runtime.evaluate import episode_specs, format_table, summarise, write_results


def _row(seed: int, category: str, paper: bool, strict: bool, phase: str | None) -> dict:
    return {"seed": seed, "category": category, "instance": 0, "status": "failed" if phase else "succeeded",
            "failed_state": phase, "failed_phase": phase, "reason": "r", "delta_p_m": 0.01, "delta_q_deg": 5.0,
            "bad_contacts": ["left:a-b"] if phase == "assemble" else [], "success_paper": paper,
            "success_strict": strict, "sim_time": 9.0, "wall_time": 20.0 + seed, "run_dir": ""}


def test_episodes_cycle_through_the_split_categories_with_distinct_instances():
    specs = episode_specs("novel_instances", 2 * len(TRAIN_CATEGORIES) + 1)
    assert [s.seed for s in specs] == list(range(len(specs)))
    assert [s.category for s in specs[: len(TRAIN_CATEGORIES)]] == list(TRAIN_CATEGORIES)
    first, second = specs[0], specs[len(TRAIN_CATEGORIES)]
    assert first.category == second.category and first.instance != second.instance
    assert {s.category for s in episode_specs("novel_categories", 4)} <= set(NOVEL_CATEGORIES)


def test_the_cap_task_is_evaluated_on_the_splits_bottles_only():
    specs = episode_specs("novel_instances", 7, variant="bottle_cap")
    assert [s.category for s in specs[:3]] == ["BeerBottle", "Bottle", "PillBottle"]
    assert {s.category for s in specs} <= set(BOTTLE_CATEGORIES)
    assert all(split_of(s.category, s.instance) == "novel_instances" for s in specs)
    assert {s.category for s in episode_specs("novel_categories", 4, variant="bottle_cap")} == {
        "DrinkBottle", "WineBottle"}


def test_summary_table_and_result_files(tmp_path):
    rows = [_row(0, "Mug", True, True, None), _row(1, "Mug", True, False, None),
            _row(2, "Bowl", False, False, "pick"), _row(3, "Bowl", False, False, "assemble")]
    summary = summarise(rows)
    assert summary["categories"]["Mug"] == {"episodes": 2, "success_paper": 1.0, "success_strict": 0.5,
                                            "succeeded": 2, "failed_phases": {}}
    assert summary["categories"]["Bowl"]["success_paper"] == 0.0
    assert summary["categories"]["Bowl"]["failed_phases"] == {"pick": 1, "assemble": 1}
    assert summary["overall"]["episodes"] == 4 and summary["overall"]["success_paper"] == 0.5
    assert summary["failed_phases"] == {"pick": 1, "assemble": 1}
    for r in [*summary["categories"].values(), summary["overall"]]:  # every episode accounted for
        assert r["succeeded"] + sum(r["failed_phases"].values()) == r["episodes"]
    assert summary["intervals_95"]["success_paper"][0] < 0.5 < summary["intervals_95"]["success_paper"][1]
    table = format_table(summary)
    assert "Mug" in table and " 50.0%" in table and "25.0%" in table and "pick: 1" in table
    assert "95 % interval of ALL (Wilson): paper 15.0-85.0%" in table
    assert summary["assembled_but_failed"] == {"success_paper": [], "success_strict": []}
    assert "when the run ended" not in table
    write_results(tmp_path, rows, summary)
    saved = json.loads((tmp_path / "results.json").read_text())
    assert saved["summary"]["overall"]["episodes"] == 4 and len(saved["episodes"]) == 4
    with open(tmp_path / "results.csv") as f:
        table_rows = list(csv.DictReader(f))
    assert [r["seed"] for r in table_rows] == ["0", "1", "2", "3"]
    assert table_rows[3]["bad_contacts"] == "left:a-b" and table_rows[2]["failed_phase"] == "pick"
    assert {"seed", "category", "instance", "delta_p_m", "delta_q_deg", "wall_time"} <= set(table_rows[0])


def test_parallel_episodes_with_launched_services_get_their_own_ports_and_prefix():
    from pathlib import Path

    from runtime.config import load_config
    from runtime.evaluate import _own_services

    root = Path(__file__).resolve().parents[2]
    cfgs = [load_config(root / "robot.yaml", ["services.launch=auto", *_own_services(seed)]) for seed in (0, 1)]
    endpoints = {c.services.perception.endpoint for c in cfgs} | {c.services.affordance.endpoint for c in cfgs}
    assert len(endpoints) == 4 and all(e.startswith("tcp/127.0.0.1:") for e in endpoints)
    assert cfgs[0].services.prefix != cfgs[1].services.prefix


def test_an_episode_assembled_when_it_ran_out_of_time_is_named_beside_the_rates():
    """The rates come from the poses at the end, `succeeded` from how the run ended: an episode whose pieces
    mated before the time ran out counts in the paper rate but not as a success, and the summary says which."""
    late = {**_row(7, "Mug", True, True, "assemble"), "reason": "episode exceeded task.max_sim_time_s = 40 s"}
    summary = summarise([_row(0, "Mug", True, False, None), late, _row(9, "Bowl", False, False, "pick")])
    assert summary["overall"]["succeeded"] == 1 and summary["overall"]["success_paper"] == 2 / 3
    assert summary["assembled_but_failed"] == {"success_paper": [7], "success_strict": [7]}
    table = format_table(summary)
    assert "of the failures, assembled by the paper's metric when the run ended: 1 (seed 7)" in table
    assert "assembled by the strict metric when the run ended: 1 (seed 7)" in table


def test_an_evaluation_stopped_and_run_again_runs_only_the_episodes_it_lacks(tmp_path):
    """The same folder, one episode more: the first episode's row is taken as it was (its run folder, its
    verdict), one episode runs; the same folder with other overrides is refused."""
    from pathlib import Path

    from runtime.eval_folder import EvalMismatch
    from runtime.evaluate import evaluate

    config = Path(__file__).resolve().parents[2] / "configs" / "move.yaml"
    overrides = ["recording.enabled=false", "task.max_sim_time_s=0.5"]
    out = tmp_path / "eval"
    first, summary = evaluate(config, overrides, "novel_instances", 1, out, workers=1)
    assert summary["resumed"] == 0 and summary["episodes_per_hour"] > 0
    rows, summary = evaluate(config, overrides, "novel_instances", 2, out, workers=1)
    assert [r["seed"] for r in rows] == [0, 1] and rows[0] == first[0]
    assert summary["resumed"] == 1 and summary["overall"]["episodes"] == 2
    assert len(list((out / "episodes").iterdir())) == 2 and rows[1]["status"] != "error", rows[1]["reason"]
    assert json.loads((out / "results.json").read_text())["summary"]["overall"]["episodes"] == 2
    assert "1 episodes from an earlier run" in format_table(summary)
    with pytest.raises(EvalMismatch, match="overrides"):
        evaluate(config, [*overrides, "controller.rate_hz=250"], "novel_instances", 2, out, workers=1)
