"""Repair of meshes the project did not make (the pybullet wheel's data): scans with holes and objects made
of several touching solids become one watertight solid, and the report says what changed; what has no
volume or falls apart is refused with the reason."""
from pathlib import Path

import numpy as np
import pytest
import trimesh

from objects import ObjectError
from objects.mesh_read import read_mesh
from objects.repair import repair


def _repaired(path: Path) -> tuple[trimesh.Trimesh, object]:
    return repair(*read_mesh(path, "object file"), f"object file {path}")


def test_the_open_mug_scan_becomes_one_watertight_solid(pybullet_data):
    mesh, report = _repaired(pybullet_data / "objects/mug.obj")  # a handle with 24 open edges, pushed into the wall
    assert mesh.is_watertight and mesh.is_winding_consistent and mesh.body_count == 1 and mesh.volume > 0
    assert report.holes_closed == 2 and report.parts_rebuilt == 1 and report.solids_merged == 2
    assert report.volume_after == pytest.approx(mesh.volume) and report.volume_after == pytest.approx(227e-6, rel=0.01)
    assert report.summary() == ("repaired: 2 holes closed, 1 part rebuilt watertight, 2 solids merged into one; "
                                "volume 227.3 -> 226.9 cm^3")


@pytest.mark.parametrize("name", ["duck_vhacd.obj", "random_urdfs/000/000.obj"])
def test_touching_solids_are_merged_into_one(pybullet_data, name):
    mesh, report = _repaired(pybullet_data / name)  # V-HACD parts: convex pieces that meet along faces
    assert mesh.is_watertight and mesh.body_count == 1
    assert report.solids_merged == 5 and report.gap_closed > 0
    assert report.volume_after == pytest.approx(report.volume_before, rel=0.01)
    assert "5 solids merged into one (grown" in report.summary()


def test_a_clean_mesh_is_used_as_it_is(pybullet_data):
    mesh, report = _repaired(pybullet_data / "bunny.obj")
    assert not report.changed and report.summary().startswith("watertight, one solid: used as it is")
    vertices, faces = read_mesh(pybullet_data / "bunny.obj", "object file")
    assert len(mesh.faces) == len(faces)


def test_holes_degenerate_faces_and_specks(tmp_path):
    box = trimesh.creation.box((0.05, 0.05, 0.05))
    sliver = [[0, 0, 0.1], [0.01, 0, 0.1], [0.02, 0, 0.1]]  # three points on a line: zero area
    speck = trimesh.creation.box((0.002, 0.002, 0.002)).apply_translation((0.1, 0, 0))
    vertices = np.vstack([box.vertices, sliver, speck.vertices])
    faces = np.vstack([box.faces[1:], [[8, 9, 10]], speck.faces + 11])
    mesh, report = repair(vertices, faces, "object file x.obj")
    assert mesh.is_watertight and mesh.volume == pytest.approx(0.05**3)
    assert (report.holes_closed, report.faces_dropped, report.strays_dropped) == (1, 1, 1)


def test_what_cannot_become_a_solid_is_refused_with_the_reason(pybullet_data):
    for name in ("plane.obj", "cloth_z_up.obj"):
        with pytest.raises(ObjectError, match=rf"{name} encloses no volume: \d+ faces of open or flat surface"):
            _repaired(pybullet_data / name)
    soup = np.random.default_rng(0).random((60, 3)) * 0.1  # 20 loose triangles
    with pytest.raises(ObjectError, match=r"soup.obj encloses no volume: 20 faces of open or flat surface \(60 open"):
        repair(soup, np.arange(60).reshape(-1, 3), "object file soup.obj")
    with pytest.raises(ObjectError, match="all 1 faces are degenerate"):
        repair(np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0.0]]), np.array([[0, 1, 2]]), "object file line.obj")
    capsule = trimesh.creation.capsule(height=0.08, radius=0.03)
    two = trimesh.util.concatenate([capsule, capsule.copy().apply_translation([0.2, 0, 0])])
    with pytest.raises(ObjectError, match=r"two.obj consists of 2 separate solids \(0.14 apart at the closest"):
        repair(two.vertices, two.faces, "object file two.obj")


def test_a_one_sheet_open_cup_is_closed_at_its_rim():
    cylinder = trimesh.creation.cylinder(radius=0.03, height=0.1, sections=32)
    cup = cylinder.faces[cylinder.face_normals[:, 2] < 0.5]  # the side and the bottom: a scan seen from above
    mesh, report = repair(cylinder.vertices, cup, "object file cup.obj")
    assert mesh.is_watertight and report.holes_closed == 1 and report.parts_rebuilt == 1
    assert mesh.volume == pytest.approx(cylinder.volume, rel=1e-6)  # a filled-in cup: the rim's hole closed
