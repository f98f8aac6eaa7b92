"""The assembly skills on the real sim with a box broken in two: the oracle assembles it; a grasp that
can never pass its check takes the retry path with a new candidate each time; with none in reach, the retry
plans again; a timeout ends the episode naming the phase."""
from __future__ import annotations

from pathlib import Path

from runtime.config import load_config
from runtime.episode import run_episode
from runtime.recording_reader import entities, load_chunks, texts

ROOT = Path(__file__).resolve().parents[2]


def _run(overrides: list[str], tmp_path: Path, extra: list[str]):
    cfg = load_config(ROOT / "robot.yaml", [*overrides, *extra])
    return run_episode(cfg, tmp_path)


def _phase_values(chunks: list, phase: str) -> list[float]:
    """The values of `/task/phase/<phase>` in logging order (the first state is entered before the clock's
    first tick, so these rows may carry no time)."""
    values: list[float] = []
    for c in chunks:
        if c.entity_path == f"/task/phase/{phase}" and not c.is_static:
            rb = c.to_record_batch()
            values += [float(v[0]) for v in rb.column("Scalars:scalars").to_pylist()]
    return values


def test_oracle_picks_aligns_and_assembles_the_box(box_overrides, tmp_path):
    result = _run(box_overrides, tmp_path, ["recording.enabled=true"])
    v = result.verdict
    states = [t["state"] for t in v.transitions if t["outcome"] == "succeeded"]
    assert states == ["pick", "align", "assemble"], v.transitions
    assert v.status == "succeeded"
    assert v.delta_p_m is not None and v.delta_p_m < 0.03, v.delta_p_m
    assert v.delta_q_deg < 15.0, v.delta_q_deg
    assert v.success_paper
    assert "contact felt" in v.transitions[-1]["reason"], v.transitions[-1]  # stopped by feel, not by the plan
    chunks = load_chunks(result.rrd)
    for phase in ("pick", "align", "assemble"):  # each phase a span: 0 -> 1 on entry, 1 -> 0 on exit
        assert _phase_values(chunks, phase) == [0.0, 1.0, 1.0, 0.0], phase
    seen = entities(chunks)
    assert {"/world/events/contact", "/world/plan/assembly_direction", "/world/pick/chosen/approach"} <= seen, seen
    assert any(e.startswith("/world/plan/alignment_target/") for e in seen)
    assert any(t.startswith("align: pieces off their targets") for t in texts(chunks, "/task/events"))


def test_pieces_left_off_their_alignment_targets_fail_the_alignment_naming_the_miss(box_overrides, tmp_path):
    # Held to a tenth of a millimetre, the box's halves (aligned within a few millimetres) count as left off.
    v = _run(box_overrides, tmp_path, ["task.states.align.params.max_miss_m=0.0001"]).verdict
    assert [t["state"] for t in v.transitions] == ["pick", "align"], v.transitions
    assert v.status == "failed" and v.failed_phase == "align"
    assert "stayed off their alignment targets by left" in v.reason and "max_miss_m = 0.1 mm" in v.reason, v.reason


def test_a_failed_grasp_takes_the_retry_path(box_overrides, tmp_path):
    # A finger gap wider than any side of the box (5 x 3.5 x 5 cm): every grasp check fails, every retry
    # takes the next candidate (which may also fail on the way there: the failed grasps have moved the box).
    v = _run(box_overrides, tmp_path, ["task.states.pick.params.min_finger_gap_m=0.06", "task.states.pick.retries=1",
                                    "task.states.pick.timeout_s=12"]).verdict
    picks = [t for t in v.transitions if t["state"] == "pick"]
    assert [t["attempt"] for t in picks] == [0, 1]
    assert [t["target"] for t in picks] == ["pick", "fail"]
    assert all(t["outcome"] == "failed" for t in picks), picks
    assert "nothing grasped" in picks[0]["reason"], picks[0]
    assert v.status == "failed" and v.failed_phase == "pick"
    assert not v.success_paper and not v.success_strict


def test_a_timeout_ends_the_episode_in_its_phase(box_overrides, tmp_path):
    v = _run(box_overrides, tmp_path, ["task.states.pick.timeout_s=0.5", "task.states.pick.retries=0"]).verdict
    assert v.status == "failed"
    assert v.failed_state == "pick" and v.failed_phase == "pick"
    assert v.transitions[-1]["outcome"] == "timed_out"
    assert "timed out" in v.reason


def test_where_something_meets_at_the_gap_the_pieces_are_aligned_further_apart_and_still_assembled(box_overrides,
                                                                                                    tmp_path):
    # Held 5 cm clear of everything, the box's halves meet at every pose 0 cm apart: align takes the first of
    # the wider gaps at which nothing does, and the push from there assembles them.
    align = "task.states.align.params"
    v = _run(box_overrides, tmp_path, [f"{align}.gap_m=0.0", f"{align}.clearance_m=0.05",
                                       f"{align}.wider_gaps_m=[0.12, 0.2]"]).verdict
    assert [t["state"] for t in v.transitions if t["outcome"] == "succeeded"] == ["pick", "align", "assemble"]
    assert v.transitions[1]["reason"].endswith("the pieces 12 cm apart)"), v.transitions[1]
    assert v.success_paper and v.delta_p_m < 0.03, (v.delta_p_m, v.delta_q_deg)


def test_a_seam_up_half_is_set_down_for_the_table_to_hold_and_the_other_brought_down_onto_it(stacked_box_overrides,
                                                                                            tmp_path):
    # Any hand on the bottom half (seam up) would sit where the top half comes in: the left arm sets it down
    # at the table's centre and goes back; the right arm alone brings the top half down onto it.
    result = _run(stacked_box_overrides, tmp_path, [])
    v = result.verdict
    first = v.transitions[0]
    assert first["state"] == "pick" and first["outcome"] == "failed", v.transitions
    assert "lay seam-up" in first["reason"] and "for the table to hold" in first["reason"], first
    states = [t["state"] for t in v.transitions if t["outcome"] == "succeeded"]
    assert states == ["pick", "align", "assemble"], v.transitions
    assert "on the table" in v.transitions[1]["reason"] and "moved right" in v.transitions[-1]["reason"]
    assert "moved left" not in v.transitions[-1]["reason"]
    assert v.status == "succeeded" and v.success_paper, (v.delta_p_m, v.delta_q_deg, v.reason)
    assert v.delta_p_m < 0.02, v.delta_p_m


def test_with_no_grasp_candidate_in_reach_the_next_attempt_plans_again(box_overrides, tmp_path):
    # The arms' bases raised 1.2 m above the table: no candidate is reachable, and each retry draws new
    # candidates instead of failing on the same list again.
    result = _run(box_overrides, tmp_path, ["arms.0.base.xyz=[0.0, -0.6, 1.2]", "arms.1.base.xyz=[0.0, 0.6, 1.2]",
                                             "task.states.pick.retries=1", "recording.enabled=true"])
    v = result.verdict
    picks = [t for t in v.transitions if t["state"] == "pick"]
    assert [t["attempt"] for t in picks] == [0, 1], v.transitions
    assert all("no reachable grasp candidate left" in t["reason"] for t in picks), [t["reason"] for t in picks]
    events = texts(load_chunks(result.rrd), "/task/events")
    assert sum(e.startswith("pick: plan from") for e in events) == 2, events
    assert any(e.endswith("no reachable grasp candidate left; planning again") for e in events), events
    assert v.status == "failed" and v.failed_phase == "pick"
