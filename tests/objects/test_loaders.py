"""Loaders for real meshes: whole files in every format, piece files with poses, the Breaking Bad
layout, and clear errors for bad files."""
from pathlib import Path

import numpy as np
import pytest
import trimesh

from objects import ObjectError, ObjectSpec, load_asset
from objects.fracture import fracture
from objects.loaders import breaking_bad_fractures, load_mesh, load_piece_fragments, load_whole_solid


def _capsule() -> trimesh.Trimesh:
    return trimesh.creation.capsule(height=0.08, radius=0.03, count=[24, 24])


@pytest.mark.parametrize("suffix", [".obj", ".stl", ".ply", ".glb"])
def test_whole_mesh_in_any_format_loads_centred_and_fractures(tmp_path, suffix):
    path = tmp_path / f"capsule{suffix}"
    _capsule().export(path)
    solid = load_whole_solid(path)
    assert solid.volume() == pytest.approx(_capsule().volume, rel=1e-6)
    fragments = fracture(solid, 2, np.random.default_rng(0))
    assert sum(f.volume for f in fragments) == pytest.approx(solid.volume(), rel=1e-6)


def test_a_users_whole_object_becomes_an_external_asset(tmp_path):
    path = tmp_path / "capsule.stl"
    _capsule().export(path)
    asset = load_asset(ObjectSpec(file=path, pieces=2, scale=1.5), tmp_path / "cache")
    assert asset.split == "external" and asset.id.startswith("file-capsule-")
    total = sum(p.volume for p in asset.pieces)
    assert total == pytest.approx(_capsule().volume * 1.5**3, rel=1e-6)
    assert all(p.seam_face_mask.any() for p in asset.pieces)


def test_wrong_units_are_caught(tmp_path):
    path = tmp_path / "capsule_mm.obj"
    _capsule().apply_scale(1000.0).export(path)
    with pytest.raises(ObjectError, match=r"capsule_mm.obj: the object is 140 m across after scale 1; .*0.001 for millimetres"):
        load_whole_solid(path)
    assert load_whole_solid(path, scale=0.001).volume() == pytest.approx(_capsule().volume, rel=1e-6)


def test_small_holes_are_repaired(tmp_path):
    box = trimesh.creation.box((0.05, 0.05, 0.05))
    holed = trimesh.Trimesh(box.vertices, box.faces[1:], process=False)
    path = tmp_path / "holed.obj"
    holed.export(path)
    mesh = load_mesh(path)
    assert mesh.is_watertight and mesh.volume == pytest.approx(0.05**3)


def test_unrepairable_and_bad_files_are_rejected_clearly(tmp_path):
    tube = trimesh.creation.cylinder(radius=0.03, height=0.1, sections=32)
    open_tube = trimesh.Trimesh(tube.vertices, tube.faces[np.abs(tube.face_normals[:, 2]) < 0.5], process=False)
    open_path = tmp_path / "open_tube.obj"
    open_tube.export(open_path)
    with pytest.raises(ObjectError, match=r"open_tube.obj is not watertight and could not be repaired \(\d+ open edges\)"):
        load_mesh(open_path)
    empty = tmp_path / "empty.obj"
    empty.write_bytes(b"")
    with pytest.raises(ObjectError, match="empty.obj is empty"):
        load_mesh(empty)
    with pytest.raises(ObjectError, match="missing.stl does not exist"):
        load_mesh(tmp_path / "missing.stl")
    garbage = tmp_path / "garbage.obj"
    garbage.write_text("this is not a mesh\n")
    with pytest.raises(ObjectError, match="garbage.obj"):
        load_mesh(garbage)
    with pytest.raises(ObjectError, match="unsupported mesh format '.txt'"):
        load_mesh(Path(garbage).rename(tmp_path / "notes.txt"))
    two = trimesh.util.concatenate([_capsule(), _capsule().apply_translation([0.2, 0, 0])])
    two_path = tmp_path / "two.obj"
    two.export(two_path)
    with pytest.raises(ObjectError, match="two.obj consists of 2 separate solids"):
        load_whole_solid(two_path)
    with pytest.raises(ObjectError, match="does not exist"):
        load_asset(ObjectSpec(file=tmp_path / "nothing.obj"), tmp_path / "cache")


def test_piece_files_with_assembled_poses(cut_cylinder_files, tmp_path):
    bottom, top = cut_cylinder_files
    reference = load_piece_fragments([bottom, top], None)
    moved = trimesh.load(top, process=False)
    shift = np.eye(4)
    shift[:3, :3] = trimesh.transformations.rotation_matrix(0.7, [1, 0, 0])[:3, :3]
    shift[:3, 3] = [0.3, -0.1, 0.2]
    moved.apply_transform(shift)
    moved_path = tmp_path / "top_moved.obj"
    moved.export(moved_path)
    fragments = load_piece_fragments([bottom, moved_path], [np.eye(4), np.linalg.inv(shift)])
    for a, b in zip(reference, fragments):
        assert a.volume == pytest.approx(b.volume, rel=1e-6)  # OBJ text keeps ~8 digits
        np.testing.assert_allclose(a.vertices.mean(0), b.vertices.mean(0), atol=1e-6)
        assert b.seam.any()
    # the flat cut's seam faces are exactly the faces on the plane z = 0.01 (before re-centring)
    assert np.allclose(np.ptp(reference[1].vertices[np.unique(reference[1].faces[reference[1].seam])][:, 2]), 0.0)
    with pytest.raises(ObjectError, match=r"piece_poses\[1\].*not a rigid"):
        load_piece_fragments([bottom, top], [np.eye(4), 2 * np.eye(4)])


def test_breaking_bad_layout(cut_cylinder_files, tmp_path):
    root = tmp_path / "breaking_bad"
    for shape in ("shape_a", "shape_b"):
        for k in (0, 1):
            folder = root / "Mug" / shape / f"fractured_{k}"
            folder.mkdir(parents=True)
            for i, source in enumerate(cut_cylinder_files):
                (folder / f"piece_{i}.obj").write_bytes(source.read_bytes())
    (root / "Vase" / "shape_c" / "fractured_0").mkdir(parents=True)
    fractures = list(breaking_bad_fractures(root, categories=("Mug",)))
    assert [(f.shape, f.fracture) for f in fractures] == [("shape_a", 0), ("shape_a", 1), ("shape_b", 0), ("shape_b", 1)]
    first = fractures[0]
    asset = load_asset(ObjectSpec(piece_files=list(first.piece_files)), tmp_path / "cache")
    assert asset.split == "external" and len(asset.pieces) == 2
    assert asset.category == "Mug" and asset.id.startswith("bb-Mug-shape_a-f0-")
    assert all(p.seam_face_mask.any() for p in asset.pieces)
    with pytest.raises(ObjectError, match="fractured_0 has 0 piece_<i>.obj files"):
        list(breaking_bad_fractures(root))
