"""`runtime review` as a command: the text layout and `--json`."""
from __future__ import annotations

import json

import pytest

from runtime.cli import main

pytestmark = pytest.mark.slow


def test_text_names_outcome_timeline_failure_and_moments(pick_failure, capsys):
    assert main(["review", str(pick_failure)]) == 0
    text = capsys.readouterr().out
    assert "outcome: FAILED in pick" in text and "delta_p" in text and "bad contacts: none" in text
    assert text.count("\n  pick ") == 2  # two attempts in the timeline
    assert "failure: pick (phase pick)" in text and "the fingers closed on nothing" in text
    assert "key moments:" in text and "enter pick (retry 1)" in text
    assert max(len(line) for line in text.splitlines()[2:]) <= 110


def test_json_is_one_object_matching_the_verdict(align_failure, capsys):
    assert main(["review", str(align_failure / "recording.rrd"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    verdict = json.loads((align_failure / "verdict.json").read_text())
    assert out["status"] == verdict["status"] and out["failure"]["state"] == verdict["failed_state"] == "align"
    misses = out["failure"]["evidence"]["signals"]["target_misses"]
    assert set(misses) == {"left", "right"} and all(misses.values())
