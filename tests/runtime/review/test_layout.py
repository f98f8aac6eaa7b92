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


def test_the_first_bad_contact_during_the_push_is_a_line_of_its_own():
    from runtime.review.analysis import Review
    from runtime.review.layout import render

    assembly = {"delta_p_m": 0.122, "delta_q_deg": 6.2, "bad_contacts": [], "success_paper": False,
                "success_strict": False,
                "push_contact": {"time": 13.28, "contacts": ["left:left/panda_hand-piece_1"], "delta_p_m": 0.122}}
    r = Review(rrd="x.rrd", run_dir=".", seed=2, status="failed", reason="not assembled", criterion="assembled_paper",
               sim_time=13.6, wall_time=31.9, assembly=assembly, timeline=[], failure=None, moments=[])
    text = render(r)
    assert ("first bad contact during the push: left:left/panda_hand-piece_1 at 13.28 s, the pieces 12.2 cm apart"
            in text)
    assert "during the push" not in render(Review(**{**r.__dict__, "assembly": {**assembly, "push_contact": None}}))
