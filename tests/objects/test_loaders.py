"""Loaders for real meshes: whole files in every format, repaired and sized, piece files with poses that
must fit together, the Breaking Bad layout, and clear errors for bad files."""
from pathlib import Path

import numpy as np
import pytest
import trimesh

from objects import ObjectError, ObjectSpec, load_asset
from objects.fracture import fracture
from objects.geometry import to_trimesh
from objects.loaders import breaking_bad_fractures, load_mesh, load_piece_fragments, load_whole_solid, piece_files_in


def _capsule() -> trimesh.Trimesh:
    return trimesh.creation.capsule(height=0.08, radius=0.03, count=[24, 24])


@pytest.mark.parametrize("suffix", [".obj", ".stl", ".ply", ".glb"])
def test_whole_mesh_in_any_format_loads_centred_and_fractures(tmp_path, suffix):
    path = tmp_path / f"capsule{suffix}"
    _capsule().export(path)
    solid, report = load_whole_solid(path)
    assert not report.changed and report.file == str(path)
    assert solid.volume() == pytest.approx(_capsule().volume, rel=1e-6)
    fragments = fracture(solid, 2, np.random.default_rng(0))
    assert sum(f.volume for f in fragments) == pytest.approx(solid.volume(), rel=1e-6)


def test_wrong_units_are_caught_and_size_m_scales(tmp_path):
    path = tmp_path / "capsule_mm.obj"
    _capsule().apply_scale(1000.0).export(path)
    with pytest.raises(ObjectError, match=r"capsule_mm.obj: the object is 140 m across after scale 1; .*0.001 for millimetres"):
        load_whole_solid(path)
    assert load_whole_solid(path, scale=0.001)[0].volume() == pytest.approx(_capsule().volume, rel=1e-6)
    solid, report = load_whole_solid(path, size_m=0.07)  # the longest side: 8 cm of cylinder + 2 x 3 cm of caps
    assert np.ptp(np.reshape(solid.bounding_box(), (2, 3)), axis=0).max() == pytest.approx(0.07)
    assert report.scale == pytest.approx(0.0005)


def test_the_open_mug_scan_becomes_a_solid_in_its_object_frame(pybullet_data):
    solid, report = load_whole_solid(pybullet_data / "objects/mug.obj", size_m=0.1)
    assert len(solid.decompose()) == 1 and solid.genus() == 1  # the handle's loop
    assert report.solids_merged == 2 and report.holes_closed == 2
    assert report.as_dict()["volume_after_m3"] == pytest.approx(solid.volume(), rel=1e-9)
    np.testing.assert_allclose(to_trimesh(solid).center_mass, 0.0, atol=1e-9)  # the object frame


def test_small_holes_are_repaired(tmp_path):
    box = trimesh.creation.box((0.05, 0.05, 0.05))
    holed = trimesh.Trimesh(box.vertices, box.faces[1:], process=False)
    path = tmp_path / "holed.obj"
    holed.export(path)
    mesh, report = load_mesh(path)
    assert mesh.is_watertight and mesh.volume == pytest.approx(0.05**3) and report.holes_closed == 1


def test_unrepairable_and_bad_files_are_rejected_clearly(tmp_path):
    flat = trimesh.Trimesh([[0, 0, 0], [0.1, 0, 0], [0.1, 0.1, 0], [0, 0.1, 0]], [[0, 1, 2], [0, 2, 3]])
    flat_path = tmp_path / "flat.obj"
    flat.export(flat_path)
    with pytest.raises(ObjectError, match=r"flat.obj encloses no volume: 2 faces of open or flat surface"):
        load_mesh(flat_path)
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
    reference, reports = load_piece_fragments([bottom, top], None)
    assert [r.changed for r in reports] == [False, False]
    moved = trimesh.load(top, process=False)
    shift = np.eye(4)
    shift[:3, :3] = trimesh.transformations.rotation_matrix(0.7, [1, 0, 0])[:3, :3]
    shift[:3, 3] = [0.3, -0.1, 0.2]
    moved.apply_transform(shift)
    moved_path = tmp_path / "top_moved.obj"
    moved.export(moved_path)
    fragments, _ = load_piece_fragments([bottom, moved_path], [np.eye(4), np.linalg.inv(shift)])
    for a, b in zip(reference, fragments):
        assert a.volume == pytest.approx(b.volume, rel=1e-6)  # OBJ text keeps ~8 digits
        np.testing.assert_allclose(a.vertices.mean(0), b.vertices.mean(0), atol=1e-6)
        assert b.seam.any()
    # the flat cut's seam faces are exactly the faces on the plane z = 0.01 (before re-centring)
    assert np.allclose(np.ptp(reference[1].vertices[np.unique(reference[1].faces[reference[1].seam])][:, 2]), 0.0)
    with pytest.raises(ObjectError, match=r"piece_poses\[1\].*not a rigid"):
        load_piece_fragments([bottom, top], [np.eye(4), 2 * np.eye(4)])
    with pytest.raises(ObjectError, match=r"piece file .*top_moved.obj shares no seam with the other pieces: [\d.]+"):
        load_piece_fragments([bottom, moved_path], None)
    sunk = np.eye(4)
    sunk[2, 3] = -0.05  # the top half pushed 5 cm down into the bottom one
    with pytest.raises(ObjectError, match=r"piece files .*bottom.obj and .*top.obj interpenetrate: they overlap by"):
        load_piece_fragments([bottom, top], [np.eye(4), sunk])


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
    assert piece_files_in(first.piece_files[0].parent) == list(first.piece_files)
    with pytest.raises(ObjectError, match="shape_c/fractured_0 has 0 mesh files; piece files need at least 2"):
        piece_files_in(root / "Vase" / "shape_c" / "fractured_0")
