import json

import pytest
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


def test_add_a_users_mesh_then_list_it(pybullet_data, tmp_path, capsys):
    """The open mug scan through the whole pipeline: repaired, fractured, decomposed, cached, listed."""
    cache = tmp_path / "cache"
    mug = pybullet_data / "objects/mug.obj"
    assert main(["add", str(mug), "--name", "scanmug", "--size-m", "0.12", "--cache-dir", str(cache)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == f"{mug}: repaired: 2 holes closed, 1 part rebuilt watertight, 2 solids merged into one; volume " \
                     "218.3 -> 217.9 cm^3"
    assert out[1].startswith("added file-scanmug-") and "(2 pieces: " in out[1]
    assert """--set 'scene.object={"file": """ in out[2] and '"size_m": 0.12' in out[2]
    asset_id = out[1].split()[1]
    (entry,) = cache.glob("*/*/record.json")
    record = json.loads(entry.read_text())
    assert record["id"] == asset_id and record["split"] == "external" and record["category"] == "scanmug"
    (repair,) = record["repair"]
    assert repair["solids_merged"] == 2 and repair["file"] == str(mug)
    assert sum(p["volume"] for p in record["pieces"]) == pytest.approx(repair["volume_after_m3"], rel=1e-6)
    assert all(p["seam_faces"] > 0 for p in record["pieces"])
    assert main(["list", "--cache-dir", str(cache)]) == 0
    assert f"  {asset_id}" in capsys.readouterr().out.split("external: 1\n")[1]


def test_add_refuses_a_bad_mesh_in_one_line(tmp_path, capsys):
    bad = tmp_path / "box.obj"
    bad.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n")
    assert main(["add", str(bad), "--cache-dir", str(tmp_path)]) == 2
    assert capsys.readouterr().err == (f"error: object file {bad}: line 4: face 1 refers to vertex 4, but the file "
                                       "has 3 vertices\n")
    assert main(["add", str(bad), "--size-m", "3", "--cache-dir", str(tmp_path)]) == 2
    assert "size_m: Input should be less than or equal to 0.5" in capsys.readouterr().err


def test_add_a_folder_of_piece_files(cut_cylinder_asset, cut_cylinder_files, objects_cache, capsys):
    folder = cut_cylinder_files[0].parent
    assert main(["add", str(folder), "--cache-dir", str(objects_cache)]) == 0  # built by the fixture: a cache hit
    out = capsys.readouterr().out.splitlines()
    assert out[:2] == [f"{path}: watertight, one solid: used as it is (volume {volume:.4g} cm^3)" for path, volume in
                       zip(cut_cylinder_files, (p.volume * 1e6 for p in cut_cylinder_asset.pieces))]
    assert out[2].startswith(f"added {cut_cylinder_asset.id} (2 pieces: ")
