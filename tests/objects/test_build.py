import json
import time

import numpy as np
import pytest
import trimesh

from objects import AssetRecord, ObjectError, ObjectSpec, load_asset
from objects import build as build_module
from objects.cache import entry_dir
from objects.shapes import make_shape


def _entry_bytes(record: AssetRecord) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(record.directory.iterdir())}


def test_record_fields_and_mass_properties(statue_asset):
    a = statue_asset
    assert a.id == "Statue-0001-s0-p2" and a.category == "Statue" and a.instance == 1 and a.seed == 0
    assert a.split in ("train", "novel_instances") and a.kind == "fractured" and a.neighbours == ((0, 1),)
    assert [p.name for p in a.pieces] == ["piece_0", "piece_1"]
    for p in a.pieces:
        mesh = p.mesh()
        assert mesh.is_watertight
        assert p.mass == pytest.approx(600.0 * mesh.volume, rel=1e-9)
        np.testing.assert_allclose(p.com, mesh.center_mass, atol=1e-12)
        assert np.all(np.linalg.eigvalsh(p.inertia) > 0)
        assert p.seam_face_mask.shape == (len(mesh.faces),) and p.seam_face_mask.any()
        assert p.collision_objs
        for hull in p.collision_meshes():
            assert hull.is_convex and hull.volume > 0
        text = p.visual_obj.read_text()
        assert "\nvn " in text and "//" in text
        visual = trimesh.load(p.visual_obj, process=False)
        assert len(visual.faces) == len(mesh.faces)
    # the pieces' frames coincide with the unbroken object's, whose centroid is the origin
    volumes = np.array([p.volume for p in a.pieces])
    np.testing.assert_allclose((volumes[:, None] * np.array([p.com for p in a.pieces])).sum(0), 0.0, atol=1e-9)


def test_same_spec_gives_same_key_and_bytes_in_another_cache(statue_asset, tmp_path):
    again = load_asset(ObjectSpec(category="Statue", instance=1, seed=0), tmp_path)
    assert again.cache_key == statue_asset.cache_key
    assert _entry_bytes(again) == _entry_bytes(statue_asset)


def test_other_seed_or_settings_give_other_keys():
    def key(**fields) -> str:
        return build_module.asset_key(build_module.plan_build(ObjectSpec(**fields)))

    base = key(category="Statue", instance=1)
    assert base == key(category="Statue", instance=1)
    others = [key(category="Statue", instance=1, seed=1), key(category="Statue", instance=1, density=700.0),
              key(category="Statue", instance=1, pieces=3), key(category="Statue", instance=2)]
    assert len({base, *others}) == 5


def test_cache_hit_is_fast_and_does_not_rebuild(statue_asset, objects_cache, monkeypatch):
    def no_build(*args, **kwargs):
        raise AssertionError("a cache hit must not rebuild")

    monkeypatch.setattr(build_module, "build_entry", no_build)
    start = time.perf_counter()
    hit = load_asset(ObjectSpec(category="Statue", instance=1, seed=0), objects_cache)
    assert time.perf_counter() - start < 0.5  # generous; the benchmark measures the real figure
    assert hit.directory == statue_asset.directory


def test_interrupted_build_leaves_no_entry(tmp_path, monkeypatch):
    def crash(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr("objects.store.convex_parts", crash)
    spec = ObjectSpec(category="Cup", instance=0)
    with pytest.raises(KeyboardInterrupt):
        load_asset(spec, tmp_path)
    key = build_module.asset_key(build_module.plan_build(spec))
    assert not entry_dir(tmp_path, key).exists()
    assert not list(tmp_path.rglob(".tmp-*"))


def test_failed_fracture_is_reported_with_the_asset_id(tmp_path, monkeypatch):
    def fail(*args, **kwargs):
        raise ObjectError("fracture failed: test")

    monkeypatch.setattr(build_module, "fracture", fail)
    with pytest.raises(ObjectError, match="Cup-0000-s0-p2: fracture failed"):
        load_asset(ObjectSpec(category="Cup", instance=0), tmp_path)


def test_record_json_has_no_absolute_cache_paths(statue_asset):
    text = (statue_asset.directory / "record.json").read_text()
    assert str(statue_asset.directory) not in text
    assert json.loads(text)["cache_key"] == statue_asset.cache_key


def test_surface_samples_carry_seam_labels(statue_asset):
    piece = statue_asset.pieces[0]
    points, normals, on_seam = piece.sample_surface(2048, seed=1)
    assert points.shape == (2048, 3) and normals.shape == (2048, 3) and on_seam.dtype == bool
    assert 0 < on_seam.mean() < 0.9
    np.testing.assert_array_equal(points, piece.sample_surface(2048, seed=1)[0])
    other = statue_asset.pieces[1].mesh()
    _, distance, _ = trimesh.proximity.closest_point(other, points[on_seam][:200])
    assert np.median(distance) < 1e-6  # seam points of one piece lie on the other piece


def test_multi_fragment_asset(objects_cache):
    asset = load_asset(ObjectSpec(category="ToyFigure", instance=2, pieces=3), objects_cache)
    assert asset.id == "ToyFigure-0002-s0-p3" and len(asset.pieces) == 3
    assert {i for pair in asset.neighbours for i in pair} == {0, 1, 2}
    meshes = [p.mesh() for p in asset.pieces]
    assert all(m.is_watertight for m in meshes)
    whole = make_shape("ToyFigure", 2).volume()
    assert sum(m.volume for m in meshes) == pytest.approx(whole, rel=1e-6)
