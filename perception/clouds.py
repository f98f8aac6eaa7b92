"""Depth image -> per-part point clouds with normals in the world frame.

Steps: back-project every measured pixel with the intrinsics and the camera pose; keep pixels whose
label names a part and whose point lies in the workspace box; fit a normal per pixel to its image
neighbours on the same part and surface (PCA over a small window, oriented towards the camera, so it
points out of the visible surface); then farthest-point sample each part to N points.
"""
from __future__ import annotations

import numpy as np

from hw.types import Frame
from perception.config import PerceptionServiceConfig
from perception.observation import Observation, PartCloud

# The paper crops to 30000 points before farthest-point sampling; a stride keeps it deterministic.
MAX_FPS_INPUT = 30000


class PerceptionError(ValueError):
    """The frame cannot yield the clouds (no labels, a part not visible...); the message says which."""


def backproject(frame: Frame) -> tuple[np.ndarray, np.ndarray]:
    """(H, W, 3) world points and the (H, W) mask of measured pixels."""
    intr = frame.intrinsics
    depth = np.asarray(frame.depth, dtype=np.float64)
    valid = np.isfinite(depth) & (depth > 0)
    z = np.where(valid, depth, 0.0)
    u = np.arange(intr.width, dtype=np.float64)[None, :]
    v = np.arange(intr.height, dtype=np.float64)[:, None]
    camera_points = np.stack([(u - intr.cx) * z / intr.fx, (v - intr.cy) * z / intr.fy, z], axis=-1)
    rotation, translation = frame.X_WC[:3, :3], frame.X_WC[:3, 3]
    return camera_points @ rotation.T + translation, valid


def pixel_normals(world: np.ndarray, depth: np.ndarray, same_surface: np.ndarray, pixels: np.ndarray,
                  camera_position: np.ndarray, window: int, max_depth_jump: float
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Normals at `pixels` ((K, 2) rows, cols) from a PCA of their (2w+1)^2 neighbours that lie on the
    same part (`same_surface`, a boolean image for this part) within `max_depth_jump` in depth. Returns
    the (K, 3) normals and a (K,) mask of pixels with enough neighbours for a fit."""
    height, width = depth.shape
    offsets = np.arange(-window, window + 1)
    dv, du = np.meshgrid(offsets, offsets, indexing="ij")
    rows = pixels[:, 0, None] + dv.ravel()[None, :]
    cols = pixels[:, 1, None] + du.ravel()[None, :]
    inside = (rows >= 0) & (rows < height) & (cols >= 0) & (cols < width)
    rows_c, cols_c = np.clip(rows, 0, height - 1), np.clip(cols, 0, width - 1)
    centre_depth = depth[pixels[:, 0], pixels[:, 1]][:, None]
    use = inside & same_surface[rows_c, cols_c] & (np.abs(depth[rows_c, cols_c] - centre_depth) < max_depth_jump)
    neighbours = world[rows_c, cols_c]  # (K, M, 3)
    weights = use.astype(np.float64)
    count = weights.sum(axis=1)
    mean = (neighbours * weights[..., None]).sum(axis=1) / np.maximum(count, 1)[:, None]
    centred = (neighbours - mean[:, None, :]) * weights[..., None]
    covariance = np.einsum("kmi,kmj->kij", centred, centred)
    _, vectors = np.linalg.eigh(covariance)
    normals = vectors[:, :, 0]  # eigenvector of the smallest eigenvalue
    towards_camera = camera_position[None, :] - world[pixels[:, 0], pixels[:, 1]]
    normals *= np.where((normals * towards_camera).sum(axis=1) < 0, -1.0, 1.0)[:, None]
    return normals, count >= 6


def farthest_point_sample(points: np.ndarray, n: int) -> np.ndarray:
    """Indices of `n` points spread by farthest-point sampling, starting from the point farthest from
    the centroid (deterministic). With fewer than `n` points, all are kept and repeated in order."""
    count = len(points)
    if count <= n:
        return np.arange(n) % count
    x, y, z = (np.ascontiguousarray(points[:, i], dtype=np.float32) for i in range(3))
    centroid = points.mean(axis=0)
    current = int(np.argmax(((points - centroid) ** 2).sum(axis=1)))
    nearest = np.full(count, np.inf, dtype=np.float32)
    chosen = np.empty(n, dtype=np.int64)
    for i in range(n):
        chosen[i] = current
        dx, dy, dz = x - x[current], y - y[current], z - z[current]
        np.minimum(nearest, dx * dx + dy * dy + dz * dz, out=nearest)
        current = int(np.argmax(nearest))
    return chosen


def part_clouds(frame: Frame, config: PerceptionServiceConfig) -> Observation:
    """The Observation of one frame: every part named in `frame.label_names`, in name order, and the
    scene cloud (the parts' clouds merged). `imaginary` is left empty: the runtime adds it."""
    if frame.labels is None or not frame.label_names:
        raise PerceptionError(f"frame from camera {frame.camera!r} has no label image/label_names: "
                              "perception needs a segmentation to tell the parts apart")
    world, valid = backproject(frame)
    box_min, box_max = np.array(config.workspace.min), np.array(config.workspace.max)
    in_box = valid & np.all((world >= box_min) & (world <= box_max), axis=-1)
    depth = np.where(valid, frame.depth, 0.0).astype(np.float64)
    camera_position = frame.X_WC[:3, 3]
    parts: dict[str, PartCloud] = {}
    for label, name in sorted(frame.label_names.items(), key=lambda item: item[1]):
        on_part = frame.labels == label
        pixels = np.argwhere(on_part & in_box)
        if len(pixels) > MAX_FPS_INPUT:
            pixels = pixels[:: int(np.ceil(len(pixels) / MAX_FPS_INPUT))]
        normals, fitted = pixel_normals(world, depth, on_part & valid, pixels, camera_position,
                                        config.normal_window, config.max_depth_jump_m)
        pixels, normals = pixels[fitted], normals[fitted]
        if len(pixels) < config.min_part_points:
            raise PerceptionError(f"part {name!r} (label {label}) has {len(pixels)} visible points in the workspace "
                                  f"on camera {frame.camera!r}; at least min_part_points={config.min_part_points} needed")
        points = world[pixels[:, 0], pixels[:, 1]]
        keep = farthest_point_sample(points, config.n_points)
        parts[name] = PartCloud(points=points[keep], normals=normals[keep])
    scene = np.concatenate([part.points for part in parts.values()], axis=0)
    return Observation(parts=parts, scene=scene, time=frame.time)
