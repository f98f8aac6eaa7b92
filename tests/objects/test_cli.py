import json

import rerun as rr

from objects.cli import main


def test_build_list_show(tmp_path, capsys):
    cache = tmp_path / "cache"
    assert main(["build", "--categories", "Statue", "--instances", "2", "--jobs", "2", "--cache-dir", str(cache)]) == 0
    assert "built 2 of 2 assets" in capsys.readouterr().out
    assert main(["list", "--json", "--cache-dir", str(cache)]) == 0
    listed = json.loads(capsys.readouterr().out)
    assert sorted(listed["train"] + listed["novel_instances"]) == ["Statue-0000-s0-p2", "Statue-0001-s0-p2"]
    assert listed["novel_categories"] == []
    assert main(["show", "Statue-0000-s0-p2", "--cache-dir", str(cache), "--out", str(tmp_path / "out"), "--directions", "60"]) == 0
    shown = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    png = open(shown["picture"], "rb").read()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    paths = {str(c.entity_path) for c in rr.chunk.RrdReader(shown["recording"]).stream()}
    assert "/world/objects/piece_0/seam" in paths and "/world/disassembly/feasible" in paths


def test_bad_input_is_reported_not_raised(tmp_path, capsys):
    assert main(["build", "--categories", "Chair", "--cache-dir", str(tmp_path)]) == 2
    assert "unknown categories Chair" in capsys.readouterr().err
    assert main(["show", "Mug-0000-s0-p2", "--cache-dir", str(tmp_path)]) == 2
    assert "no built asset with id 'Mug-0000-s0-p2'" in capsys.readouterr().err


def test_a_failed_instance_does_not_stop_the_batch(tmp_path, capsys, monkeypatch):
    import objects.cli as cli

    real = cli._build_one

    def flaky(spec, cache_dir):
        if spec["instance"] == 0:
            raise RuntimeError("boom")
        return real(spec, cache_dir)

    monkeypatch.setattr(cli, "_build_one", flaky)
    assert main(["build", "--categories", "Statue", "--instances", "1", "--first-instance", "1", "--jobs", "1",
                 "--cache-dir", str(tmp_path)]) == 0
    monkeypatch.setattr(cli, "_build_one", flaky)
    code = main(["build", "--categories", "Statue", "--instances", "2", "--jobs", "1", "--cache-dir", str(tmp_path)])
    captured = capsys.readouterr()
    assert code == 1 and "built 1 of 2 assets" in captured.out and "Statue instance 0: boom" in captured.err
