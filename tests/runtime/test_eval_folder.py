"""An evaluation's folder: the rows of finished episodes come back when it is opened again (a torn last line
dropped), a folder of another evaluation is refused naming what differs, and one writer at a time."""
from __future__ import annotations

import pytest

from runtime.eval_folder import EvalFolder, EvalMismatch, eval_identity


@pytest.fixture
def config(tmp_path):
    path = tmp_path / "robot.yaml"
    path.write_text("seed: 0\n")
    return path


def test_rows_come_back_by_seed_and_a_torn_line_is_dropped(tmp_path, config):
    identity = eval_identity(config, ["recording.enabled=false"], "novel_instances")
    with EvalFolder(tmp_path / "out") as folder:
        assert folder.open(identity) == {}
        folder.commit({"seed": 0, "category": "Mug", "instance": 1})
        folder.commit({"seed": 1, "category": "Bowl", "instance": 2})
    with open(tmp_path / "out" / "episodes.jsonl", "a") as f:
        f.write('{"seed": 2, "categ')  # a kill mid-write
    with EvalFolder(tmp_path / "out") as folder:
        held = folder.open(identity)
    assert sorted(held) == [0, 1] and held[1]["category"] == "Bowl"
    assert (tmp_path / "out" / "episodes.jsonl").read_text().endswith("}\n")


@pytest.mark.parametrize("field", ["overrides", "split", "config"])
def test_a_folder_of_another_evaluation_is_refused_naming_what_differs(tmp_path, config, field):
    with EvalFolder(tmp_path / "out") as folder:
        folder.open(eval_identity(config, [], "novel_instances"))
    overrides, split = ([], "novel_instances")
    if field == "overrides":
        overrides = ["task.states.pick.impl=oracle"]
    elif field == "split":
        split = "novel_categories"
    else:
        config.write_text("seed: 1\n")
    with EvalFolder(tmp_path / "out") as folder, pytest.raises(EvalMismatch, match=field):
        folder.open(eval_identity(config, overrides, split))


def test_one_writer_at_a_time(tmp_path, config):
    identity = eval_identity(config, [], "novel_instances")
    with EvalFolder(tmp_path / "out") as first:
        first.open(identity)
        with EvalFolder(tmp_path / "out") as second, pytest.raises(EvalMismatch, match="another evaluation"):
            second.open(identity)
    with EvalFolder(tmp_path / "out") as again:  # let go with the first
        again.open(identity)
