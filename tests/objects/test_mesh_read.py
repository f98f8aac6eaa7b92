"""Reading a mesh file: what no repair can fix is refused in one line naming the file (STL, PLY, GLB too)."""
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

from objects import ObjectError
from objects.mesh_read import read_mesh


def _box() -> trimesh.Trimesh:
    return trimesh.creation.box((0.05, 0.05, 0.05))


def _error(path: Path) -> str:
    with pytest.raises(ObjectError) as error:
        read_mesh(path, "object file")
    message = str(error.value)
    assert "\n" not in message and f"object file {path}" in message
    return message


@pytest.mark.parametrize("suffix", [".obj", ".stl", ".ply", ".glb"])
def test_every_format_reads_as_arrays(tmp_path, suffix):
    path = tmp_path / f"box{suffix}"
    _box().export(path)
    vertices, faces = read_mesh(path, "object file")
    assert len(faces) == 12 and np.isfinite(vertices).all() and faces.max() < len(vertices)


def test_missing_empty_and_unsupported_files(tmp_path):
    assert _error(tmp_path / "missing.stl").endswith("does not exist")
    (tmp_path / "empty.obj").write_bytes(b"")
    assert _error(tmp_path / "empty.obj").endswith("is empty (0 bytes)")
    (tmp_path / "notes.txt").write_text("v 0 0 0\n")
    assert "unsupported mesh format '.txt'" in _error(tmp_path / "notes.txt")
    (tmp_path / "comments.obj").write_text("# nothing here\n")
    assert _error(tmp_path / "comments.obj").endswith("contains no triangles")


def test_truncated_and_junk_binary_files(tmp_path):
    for suffix in (".stl", ".ply", ".glb"):
        whole = tmp_path / f"whole{suffix}"
        _box().export(whole)
        (tmp_path / f"cut{suffix}").write_bytes(whole.read_bytes()[:-30])
        (tmp_path / f"junk{suffix}").write_bytes(np.random.default_rng(1).bytes(3000))
    assert "binary STL header says 12 triangles (684 bytes) but the file has 654 bytes" in _error(tmp_path / "cut.stl")
    assert "truncated, or not an STL file" in _error(tmp_path / "junk.stl")
    assert "cannot be read as PLY" in _error(tmp_path / "cut.ply")
    assert "cannot be read as PLY: Not a ply file" in _error(tmp_path / "junk.ply")
    assert "cannot be read as GLB" in _error(tmp_path / "cut.glb")
    assert "cannot be read as GLB: incorrect header" in _error(tmp_path / "junk.glb")


def test_nan_vertices_and_bad_faces_in_stl_and_ply(tmp_path):
    box = _box()
    vertices = box.vertices.copy()
    vertices[3, 1] = np.nan
    with np.errstate(invalid="ignore"):  # the writer's normals of a NaN vertex
        trimesh.Trimesh(vertices, box.faces, process=False).export(tmp_path / "nan.ply")
    assert _error(tmp_path / "nan.ply").endswith("vertex 4 has a NaN coordinate")
    triangles = box.triangles.copy()
    triangles[5, 2, 0] = np.inf
    soup = trimesh.Trimesh(triangles.reshape(-1, 3), np.arange(36).reshape(-1, 3), process=False)
    with np.errstate(invalid="ignore"):
        soup.export(tmp_path / "inf.stl")
    assert _error(tmp_path / "inf.stl").endswith("triangle 6 has an infinite coordinate")
    header = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
    body = "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n"
    (tmp_path / "range.ply").write_text(header + body + "3 0 1 7\n")
    assert _error(tmp_path / "range.ply").endswith("face 1 refers to vertex 8, but the file has 3 vertices")
    (tmp_path / "twice.ply").write_text(header + body + "3 0 1 1\n")
    assert _error(tmp_path / "twice.ply").endswith("face 1 uses vertex 2 twice (a degenerate face)")


def test_a_latin1_comment_reads_in_every_text_format_without_charset_normalizer(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "charset_normalizer", None)  # as in a clean environment
    box = _box()
    files = {".obj": {}, ".ply": {"encoding": "ascii"}, ".stl": {"file_type": "stl_ascii"}}
    for suffix, options in files.items():
        path = tmp_path / f"box{suffix}"
        box.export(path, **options)
        text = path.read_bytes()
        path.write_bytes({".obj": b"# caf\xe9\n" + text,
                          ".ply": text.replace(b"\nelement", b"\ncomment caf\xe9\nelement", 1),
                          ".stl": text.replace(b"solid", b"solid caf\xe9", 1)}[suffix])
        vertices, faces = read_mesh(path, "object file")
        assert len(faces) == 12 and np.ptp(vertices, axis=0) == pytest.approx([0.05] * 3)
