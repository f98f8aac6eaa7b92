"""Reading a run back: events with their levels, the verdict from verdict.json or from the recording
alone, and a clear error for what is not a readable recording."""
from __future__ import annotations

import shutil

import pytest

from runtime.cli import main
from runtime.review.recording import RecordingError, load_run

pytestmark = pytest.mark.slow


def test_a_run_folder_reads_with_its_events_verdict_and_config(move_run):
    run = load_run(move_run)
    assert run.verdict["status"] == "succeeded" and run.config["task"]["initial"] == "ready"
    entries = [e.text for e in run.events if e.entity == "/task/state"]
    assert entries == ["enter ready", "enter reach", "enter grasp", "enter home"]
    assert all(e.level == "INFO" for e in run.events if e.entity == "/task/transitions")
    assert run.skill_of("reach") == "move" and run.application_id == "biassemble"
    assert len(run.images()) >= 2 and all(im.data for im in run.images())


def test_the_recording_alone_carries_its_verdict(move_run, tmp_path):
    alone = tmp_path / "copy.rrd"
    shutil.copy(move_run / "recording.rrd", alone)
    run = load_run(alone)
    assert run.config is None
    assert run.verdict["status"] == "succeeded" and len(run.verdict["transitions"]) == 4


@pytest.mark.parametrize("damage", ["truncated", "garbage", "empty"])
def test_a_damaged_recording_is_a_one_line_error_and_exit_2(move_run, tmp_path, capsys, damage):
    data = (move_run / "recording.rrd").read_bytes()
    bad = tmp_path / "bad.rrd"
    bad.write_bytes({"truncated": data[: len(data) // 3], "garbage": b"not a recording" * 100, "empty": b""}[damage])
    with pytest.raises(RecordingError):
        load_run(bad)
    assert main(["review", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {bad}") and err.count("\n") == 1


def test_a_missing_run_is_an_error(tmp_path, capsys):
    assert main(["review", str(tmp_path / "nothing")]) == 2
    assert "no such recording" in capsys.readouterr().err
