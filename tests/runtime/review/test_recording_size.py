"""What keeps recordings small without losing what a review reads from them: the robots' meshes decimated
(and cached), depth as 16-bit PNG in millimetres, measured velocities and gripper widths kept where they
moved (dead bands), resting poses not logged again; an evaluation records at its reduced rates unless told
otherwise."""
from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest
import rerun as rr
import trimesh
from PIL import Image
from scipy.spatial import cKDTree

from runtime.recorder import Recorder, depth_archetype
from runtime.recording_reader import load_chunks, scalars
from runtime.scene_log import MESH_CELL_M, decimate, recording_mesh
from tests.runtime.review.conftest import ROBOT_YAML


def panda_link(name: str) -> Path:
    from hw.panda.meshes import clean_mesh_dir
    from hw.panda.model import franka_panda_dir

    return clean_mesh_dir(franka_panda_dir() / "meshes") / "visual" / f"{name}.obj"


def test_a_robot_mesh_is_decimated_close_to_its_surface_and_cached(tmp_path, monkeypatch):
    import runtime.scene_log as scene_log

    monkeypatch.setattr(scene_log, "MESH_CACHE", tmp_path / "cache")
    recording_mesh.cache_clear()
    path = panda_link("link4")
    original = trimesh.load(str(path), force="mesh", process=False)
    mesh = recording_mesh(path)
    assert len(mesh["triangles"]) < len(original.faces) / 2
    assert mesh["triangles"].max() < len(mesh["positions"]) and mesh["colours"].shape == mesh["positions"].shape
    assert np.allclose(np.linalg.norm(mesh["normals"], axis=1), 1.0, atol=1e-3)
    # Every new vertex is within a cell of the original surface, and the original within a cell of them.
    far = cKDTree(original.vertices).query(mesh["positions"])[0].max()
    near = cKDTree(mesh["positions"]).query(original.vertices)[0].max()
    assert far < MESH_CELL_M * np.sqrt(3) and near < MESH_CELL_M * np.sqrt(3)
    assert len(list((tmp_path / "cache").glob("*.npz"))) == 1
    recording_mesh.cache_clear()
    again = recording_mesh(path)  # from the cache file
    assert all(np.array_equal(mesh[k], again[k]) for k in mesh)
    recording_mesh.cache_clear()


def test_decimation_merges_a_cell_and_drops_collapsed_triangles():
    vertices = np.array([[0, 0, 0], [0.001, 0, 0], [0.1, 0, 0], [0, 0.1, 0]], dtype=float)
    faces = np.array([[0, 2, 3], [1, 2, 3], [0, 1, 2]])
    normals = np.tile([0.0, 0.0, 1.0], (4, 1))
    colours = np.array([[0, 0, 0], [200, 200, 200], [10, 10, 10], [20, 20, 20]], dtype=np.uint8)
    positions, tris, unit, out_colours = decimate(vertices, faces, normals, colours, 0.01)
    assert len(positions) == 3 and len(tris) == 1  # 0 and 1 merged; the copy and the sliver gone
    assert np.allclose(positions[tris[0]], [[0.0005, 0, 0], [0.1, 0, 0], [0, 0.1, 0]])  # the winding kept
    assert out_colours[tris[0, 0]].tolist() == [100, 100, 100]
    assert np.allclose(unit, [0, 0, 1])


def test_depth_is_kept_in_millimetres_losslessly():
    depth = np.full((48, 64), 0.8, np.float32)
    depth[10:20, 10:30] = np.linspace(0.5, 0.7, 20, dtype=np.float32)
    depth[0, 0], depth[0, 1] = np.nan, np.inf
    archetype = depth_archetype(depth)
    assert isinstance(archetype, rr.EncodedDepthImage)
    blob = archetype.blob.as_arrow_array()[0].values.to_numpy(zero_copy_only=False).tobytes()
    assert archetype.meter.as_arrow_array().to_pylist() == [1000.0]
    png = Image.open(io.BytesIO(blob))
    mm = np.asarray(png).astype(int)
    assert mm.shape == depth.shape and mm[0, 0] == mm[0, 1] == 0
    assert np.abs(mm[1:] - depth[1:] * 1000).max() <= 0.5


def test_dead_bands_keep_each_move_and_the_end_of_each_plateau(tmp_path):
    path = tmp_path / "recording.rrd"
    rec = Recorder(path, "test_recording_size", "deadband", ("a",), [], flush_every=7)
    rec.series_group("a", [("/width", 1), ("/q", 2)], deadbands={"/width": 1e-3})
    width = np.r_[np.zeros(10), np.linspace(0, 0.01, 10), np.full(13, 0.01)]
    for step, w in enumerate(width):
        rec.set_time(step, step * 0.002)
        rec.group_row("a", np.array([w, step, -step]))
        rec.tick_done()
    rec.close()
    chunks = load_chunks(path)
    steps, _, values = scalars(chunks, "/width")
    assert len(steps) < len(width) * 0.6 and steps[-1] == len(width) - 1
    assert np.abs(np.interp(np.arange(len(width)), steps, values[:, 0]) - width).max() <= 2e-3
    assert list(scalars(chunks, "/q")[0]) == list(range(len(width)))  # no band: every tick


@pytest.mark.slow
def test_a_recording_is_small_per_sim_second(move_run):
    """configs/move.yaml (both arms moving all the time): the robots' meshes and everything static under
    2 MB, the rest at most 0.3 MB per sim second (it was 9 MB and ~0.35 MB/s)."""
    import json

    chunks = load_chunks(move_run / "recording.rrd")
    meshes = sum(c.to_record_batch().nbytes for c in chunks if "/visual_" in c.entity_path)
    assert meshes < 2e6
    sim_time = json.loads((move_run / "verdict.json").read_text())["sim_time"]
    total = (move_run / "recording.rrd").stat().st_size
    assert (total - meshes) / sim_time < 0.3e6, f"{total / 1e6:.2f} MB for {sim_time:.1f} sim s"


def test_an_evaluation_records_at_its_reduced_rates_unless_told_otherwise():
    from runtime.evaluate import EpisodeSpec, episode_config

    spec = EpisodeSpec(3, "Mug", 1)
    cfg = episode_config(str(ROBOT_YAML), [], spec)
    assert cfg.recording.enabled and cfg.recording.scene_hz == 10 and cfg.recording.camera_hz == 0.5
    assert not episode_config(str(ROBOT_YAML), ["recording.enabled=false"], spec).recording.enabled
    assert episode_config(str(ROBOT_YAML), ["recording.scene_hz=30"], spec).recording.scene_hz == 30
