"""The review of real runs names the right phase and cause: a pick whose grasps all fail their finger-gap
check, an align without pieces to carry, a run interrupted in its second state, and a run that succeeded."""
from __future__ import annotations

import json

import pytest

from runtime.review.analysis import review
from runtime.review.recording import load_run

pytestmark = pytest.mark.slow


def test_pick_failure_names_the_grasp_checks(pick_failure):
    r = review(load_run(pick_failure))
    assert r.status == "failed" and r.failure.state == "pick" and r.failure.phase == "pick"
    assert [(s.state, s.attempt, s.outcome) for s in r.timeline] == [("pick", 0, "failed"), ("pick", 1, "failed")]
    assert r.failure.attempts == 2 and r.failure.time == pytest.approx(r.timeline[-1].end)
    checks = r.failure.evidence["signals"]["finger_gap_checks"]
    assert all(len(checks[arm]) == 2 and not any(c["ok"] for c in checks[arm]) for arm in ("left", "right"))
    findings = " | ".join(r.failure.evidence["findings"])
    assert "the fingers closed on nothing" in findings and "2 of 2 attempts" in findings
    assert any("pick failed" in e.text and e.level == "WARN" for e in r.failure.events)
    assert any(m.what.startswith("failure in pick") for m in r.moments)


def test_align_failure_is_named_with_the_measured_misses(align_failure):
    r = review(load_run(align_failure))
    assert [(s.state, s.outcome) for s in r.timeline] == [("pick", "succeeded"), ("align", "failed")]
    assert r.failure.state == r.failure.phase == "align" and "stayed off their alignment targets" in r.failure.reason
    assert r.failure.start == pytest.approx(r.timeline[1].start) and r.failure.attempts == 1
    misses = r.failure.evidence["signals"]["target_misses"]
    for arm in ("left", "right"):  # measured after the carry and after each correction, from the recording
        assert misses[arm] and all(r.timeline[1].start < m["time"] <= r.timeline[1].end for m in misses[arm])
        assert misses[arm][-1]["mm"] > 0.1 and f"{arm} " in r.failure.reason
    assert any("pieces off their targets" in e.text for e in r.failure.events)
    assert not any(e.text.startswith("pick") for e in r.failure.events)  # only the phase's own events


def test_interrupted_run_fails_where_it_was(interrupted_run):
    r = review(load_run(interrupted_run))
    assert r.status == "interrupted" and r.failure.state == "reach" and "SIGINT" in r.reason
    assert [s.state for s in r.timeline] == ["ready", "reach"]
    assert r.timeline[-1].outcome == "interrupted" and r.timeline[-1].target is None
    assert r.failure.time == pytest.approx(r.sim_time)


def test_a_run_that_succeeded_has_no_failure(move_run):
    r = review(load_run(move_run))
    assert r.failure is None and r.status == "succeeded" and r.assembly is None
    assert [m.what for m in r.moments][-1] == "end: succeeded"
    durations = [s.duration for s in r.timeline]
    assert all(d >= 0 for d in durations) and sum(durations) == pytest.approx(r.sim_time, abs=0.01)


def test_the_json_matches_the_verdict(pick_failure):
    verdict = json.loads((pick_failure / "verdict.json").read_text())
    out = json.loads(json.dumps(review(load_run(pick_failure)).to_dict()))
    assert out["status"] == verdict["status"] and out["reason"] == verdict["reason"]
    assert out["assembly"]["delta_p_m"] == pytest.approx(verdict["delta_p_m"])
    assert out["failure"]["phase"] == verdict["failed_phase"]
    assert [(s["state"], s["outcome"], s["end"]) for s in out["timeline"]] == \
        [(t["state"], t["outcome"], t["time"]) for t in verdict["transitions"]]
