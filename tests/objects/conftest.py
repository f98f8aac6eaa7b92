"""Shared, built-once assets for the objects tests (a build runs coacd: seconds, so share it)."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import manifold3d as mf
import pytest

from objects import ObjectSpec, load_asset
from objects.geometry import to_trimesh


@pytest.fixture(scope="session")
def objects_cache(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("objects_cache")


@pytest.fixture(scope="session")
def statue_asset(objects_cache):
    """A small procedural asset (the statue's fragments decompose fastest)."""
    return load_asset(ObjectSpec(category="Statue", instance=1, seed=0), objects_cache)


@pytest.fixture(scope="session")
def cut_cylinder_files(tmp_path_factory) -> tuple[Path, Path]:
    """A cylinder (r 3 cm, h 10 cm) cut by the flat plane z = 0.01: bottom and top pieces as OBJ."""
    folder = tmp_path_factory.mktemp("cylinder")
    cylinder = mf.Manifold.cylinder(0.10, 0.03, 0.03, 48, True)
    top, bottom = cylinder.split_by_plane((0.0, 0.0, 1.0), 0.01)
    paths = (folder / "bottom.obj", folder / "top.obj")
    for solid, path in zip((bottom, top), paths):
        to_trimesh(solid).export(path)
    return paths


@pytest.fixture(scope="session")
def cut_cylinder_asset(cut_cylinder_files, objects_cache):
    return load_asset(ObjectSpec(piece_files=list(cut_cylinder_files)), objects_cache)



@pytest.fixture(scope="session")
def pybullet_data() -> Path:
    """Meshes the project did not make: the pybullet wheel's data folder (a scan-like open mug, V-HACD parts)."""
    return Path(importlib.util.find_spec("pybullet_data").origin).parent
