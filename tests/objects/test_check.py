"""The check `runtime check` runs on a user's mesh: read, validate, repair (no fracture), kept by digest."""
import pytest
import trimesh

from objects import ObjectError, ObjectSpec
from objects import loaders
from objects.check import check_object


def _never(*args, **kwargs):
    raise AssertionError("the kept answer should have been used")


def test_a_good_file_is_checked_once(pybullet_data, tmp_path, monkeypatch):
    spec = ObjectSpec(file=pybullet_data / "duck_vhacd.obj", size_m=0.15)
    (report,) = check_object(spec, tmp_path)
    assert report["solids_merged"] == 5 and report["scale"] == pytest.approx(0.15 / 1.655, rel=1e-3)
    monkeypatch.setattr(loaders, "load_whole_solid", _never)
    assert check_object(spec, tmp_path) == [report]
    assert check_object(ObjectSpec(category="Mug"), tmp_path) == []


def test_a_bad_file_is_refused_the_same_way_twice_and_an_edit_is_seen(tmp_path, monkeypatch):
    path = tmp_path / "box.obj"
    trimesh.creation.box((0.05, 0.05, 0.05)).export(path)
    spec = ObjectSpec(file=path, scale=100.0)
    message = f"object file {path}: the object is 5 m across after scale 100"
    with pytest.raises(ObjectError, match=message):
        check_object(spec, tmp_path)
    with monkeypatch.context() as patched:
        patched.setattr(loaders, "load_whole_solid", _never)
        with pytest.raises(ObjectError, match=message):
            check_object(spec, tmp_path)
    lines = path.read_text().splitlines()
    first = next(n for n, line in enumerate(lines) if line.startswith("v "))
    path.write_text("\n".join(lines[:first] + ["v nan 0 0"] + lines[first + 1:]) + "\n")
    with pytest.raises(ObjectError, match=rf"^object file {path}: line {first + 1}: vertex 1 has a NaN coordinate$"):
        check_object(spec, tmp_path)
    path.unlink()
    with pytest.raises(ObjectError, match="box.obj does not exist"):
        check_object(spec, tmp_path)


def test_piece_files_that_do_not_meet_are_refused(cut_cylinder_files, tmp_path):
    bottom, top = cut_cylinder_files
    lifted = tmp_path / "lifted.obj"
    trimesh.load(top, process=False).apply_translation((0, 0, 0.2)).export(lifted)
    assert len(check_object(ObjectSpec(piece_files=[bottom, top]), tmp_path)) == 2
    with pytest.raises(ObjectError, match=r"piece file .*lifted.obj shares no seam with the other pieces: 20 cm from"):
        check_object(ObjectSpec(piece_files=[bottom, lifted]), tmp_path)
