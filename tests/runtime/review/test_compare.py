"""`--compare`: two runs of one seed part at the first differing transition, and their joints then."""
from __future__ import annotations

import pytest

from runtime.cli import main
from runtime.review.compare import compare
from runtime.review.recording import load_run

pytestmark = pytest.mark.slow


def test_an_interrupted_run_parts_from_the_whole_one(move_run, interrupted_run):
    whole, cut = load_run(move_run), load_run(interrupted_run)
    c = compare(whole, cut)
    assert c["same_seed"]
    t = c["first_differing_transition"]
    assert t["index"] == 1 and t["fields"] == ["missing"] and t["a"]["state"] == "reach" and t["b"] is None
    interrupted_at = whole.verdict["transitions"][0]["time"]  # stopped once `ready` ended
    d = c["joints_diverge"]
    assert d is not None and interrupted_at <= d["time"] < interrupted_at + 0.5


def test_a_run_against_itself_does_not_diverge(move_run, capsys):
    run = load_run(move_run)
    c = compare(run, run)
    assert c["first_differing_transition"] is None and c["joints_diverge"] is None
    assert main(["review", "--compare", str(move_run), str(move_run)]) == 0
    assert "transitions: the same" in capsys.readouterr().out
