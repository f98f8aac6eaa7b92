"""Perception against a real Drake-rendered depth image of known geometry."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from perception.clouds import PerceptionError, farthest_point_sample, part_clouds
from perception.config import PerceptionServiceConfig, WorkspaceBox


def box_distance(points: np.ndarray, X_WB: np.ndarray, size: np.ndarray) -> np.ndarray:
    local = (points - X_WB[:3, 3]) @ X_WB[:3, :3]
    q = np.abs(local) - size / 2
    return np.abs(np.linalg.norm(np.maximum(q, 0), axis=1) + np.minimum(q.max(axis=1), 0))


def box_normal(points: np.ndarray, X_WB: np.ndarray, size: np.ndarray) -> np.ndarray:
    local = (points - X_WB[:3, 3]) @ X_WB[:3, :3]
    face = np.argmax(np.abs(local) / (size / 2), axis=1)
    normal_local = np.zeros_like(local)
    normal_local[np.arange(len(local)), face] = np.sign(local[np.arange(len(local)), face])
    return normal_local @ X_WB[:3, :3].T


def angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.degrees(np.arccos(np.clip((a * b).sum(axis=1), -1, 1)))


def test_clouds_lie_on_the_true_surfaces_within_2mm(drake_scene):
    obs = part_clouds(drake_scene.frame, PerceptionServiceConfig())
    assert list(obs.parts) == ["piece_0", "piece_1"]
    box, sphere = obs.parts["piece_0"], obs.parts["piece_1"]
    for part in (box, sphere):
        assert part.points.shape == (2048, 3) and part.normals.shape == (2048, 3)
        np.testing.assert_allclose(np.linalg.norm(part.normals, axis=1), 1.0, atol=1e-9)
    assert box_distance(box.points, drake_scene.box_pose, drake_scene.box_size).max() < 0.002
    radial = np.linalg.norm(sphere.points - drake_scene.sphere_centre, axis=1)
    assert np.abs(radial - drake_scene.sphere_radius).max() < 0.002
    # Normals point out of the surface.
    true_sphere = (sphere.points - drake_scene.sphere_centre) / radial[:, None]
    assert np.median(angle_deg(sphere.normals, true_sphere)) < 5
    assert np.median(angle_deg(box.normals, box_normal(box.points, drake_scene.box_pose, drake_scene.box_size))) < 5
    # The scene cloud is the parts merged.
    assert obs.scene.shape == (4096, 3)
    assert obs.time == drake_scene.frame.time


def test_workspace_crop_drops_points_outside_the_box(drake_scene):
    # A box that ends at y = 0 keeps the box (y < 0) and drops the sphere (centre y = 0.12, r = 0.05).
    config = PerceptionServiceConfig(workspace=WorkspaceBox(min=(-1, -1, -1), max=(1, 0.0, 1)),
                                     min_part_points=32)
    with pytest.raises(PerceptionError, match="piece_1"):
        part_clouds(drake_scene.frame, config)
    cropped = PerceptionServiceConfig(workspace=WorkspaceBox(min=(-1, -1, -1), max=(1, 1, 0.06)))
    obs = part_clouds(drake_scene.frame, cropped)
    assert obs.parts["piece_0"].points[:, 2].max() <= 0.06


def test_a_frame_without_labels_is_refused(drake_scene):
    frame = dataclasses.replace(drake_scene.frame, labels=None)
    with pytest.raises(PerceptionError, match="no label image"):
        part_clouds(frame, PerceptionServiceConfig())


def test_farthest_point_sampling_spreads_points():
    rng = np.random.default_rng(0)
    dense = rng.uniform(size=(5000, 3)) * [1, 1, 0.01]
    picked = dense[farthest_point_sample(dense, 64)]
    random = dense[rng.choice(5000, 64, replace=False)]

    def min_spacing(p):
        d = np.linalg.norm(p[:, None] - p[None], axis=-1) + np.eye(len(p)) * 10
        return d.min()
    assert min_spacing(picked) > 2 * min_spacing(random)
    assert len(np.unique(farthest_point_sample(dense, 64))) == 64
    # Fewer points than asked: all of them, repeated to the requested count.
    few = farthest_point_sample(dense[:10], 25)
    assert len(few) == 25 and set(few) == set(range(10))
