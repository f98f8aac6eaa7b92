import json

import numpy as np
import pytest

from models.data.episodes import EpisodeFormatError, EpisodeStore
from models.data.synthetic import synthetic_cut_box_pairs, synthetic_episode


def _record(seed=0):
    return synthetic_episode(np.random.default_rng(seed), synthetic_cut_box_pairs(1, seed=seed), 0)


def test_append_and_read_back(tmp_path):
    store = EpisodeStore(tmp_path)
    recs = [_record(s) for s in range(3)]
    ids = [store.append(r) for r in recs]
    assert ids == ["000001", "000002", "000003"]
    again = list(EpisodeStore(tmp_path).records())
    assert len(again) == 3
    for a, b in zip(recs, again):
        assert a.success == b.success and a.failure_phase == b.failure_phase
        np.testing.assert_allclose(a.observed_points[1], b.observed_points[1], atol=1e-6)
        np.testing.assert_allclose(a.orientations[0], b.orientations[0], atol=1e-6)
    lines = (tmp_path / "index.jsonl").read_text().splitlines()
    assert json.loads(lines[0])["version"] == 1


def test_bad_records_and_files_name_what_is_wrong(tmp_path):
    from dataclasses import replace

    rec = _record()
    with pytest.raises(EpisodeFormatError, match="failure_phase"):
        EpisodeStore(tmp_path).append(replace(rec, success=False, failure_phase="lunch"))
    with pytest.raises(EpisodeFormatError, match="orientation_1"):
        EpisodeStore(tmp_path).append(replace(rec, orientations=(np.zeros(5), rec.orientations[1])))
    store = EpisodeStore(tmp_path)
    store.append(rec)
    line = json.loads((tmp_path / "index.jsonl").read_text())
    (tmp_path / "index.jsonl").write_text(json.dumps({**line, "version": 99}) + "\n")
    with pytest.raises(EpisodeFormatError, match="index.jsonl:1: .*version 99"):
        list(store.records())
    del line["success"]
    (tmp_path / "index.jsonl").write_text(json.dumps(line) + "\n")
    with pytest.raises(EpisodeFormatError, match="missing key 'success'"):
        list(store.records())


def test_repair_drops_a_torn_line_and_uncommitted_files(tmp_path):
    store = EpisodeStore(tmp_path)
    store.append(_record(0))
    store.append(_record(1))
    index = tmp_path / "index.jsonl"
    index.write_bytes(index.read_bytes()[:-20])  # killed while writing the second line
    (tmp_path / "episodes" / ".000003.123.tmp.npz").write_bytes(b"half")
    removed = store.repair()
    assert removed[0].startswith("index.jsonl: torn last line")
    assert removed[1:] == ["episodes/.000003.123.tmp.npz", "episodes/000002.npz"]
    assert [e["id"] for e in store.entries()] == ["000001"]
    assert store.append(_record(2)) == "000002" and len(list(store.records())) == 2
    assert store.repair() == []
