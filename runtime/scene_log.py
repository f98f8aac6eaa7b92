"""What the episode logs each tick: joints (every tick; measured velocities and gripper widths only where
they moved, see DQ_DEADBAND), robot links and objects in 3D (at
`recording.scene_hz`, a pose only when it moved since the one logged before: the viewer shows the latest
pose, so a resting arm or piece costs nothing), camera images (at `recording.camera_hz`: after a first
whole frame of each camera, colour only at `recording.camera_scale` of its resolution, and none where a
perception frame of that camera was recorded within the period). Robots are drawn from the measured
joints through the kinematic model, so the same code draws a real robot; objects come from the
simulator's ground truth where there is one.

The robots' visual meshes (the Panda's are ~120k triangles, ~9 MB an arm as OBJ text) are logged as
`Mesh3D`s decimated by vertex clustering on a `MESH_CELL_M` grid (~31k triangles and ~0.8 MB an arm),
coloured from their materials, and cached on disk (`.cache/recording_meshes/`), so that a recording
carries the robots at a tenth of the size and a run does not parse the OBJ files again."""
from __future__ import annotations

import hashlib
import os
import tempfile
from functools import cache
from pathlib import Path

import numpy as np
import rerun as rr
import trimesh

from runtime.config.schema import RobotConfig
from runtime.recorder import Recorder, quat_xyzw

PIECE_COLOURS = [(230, 120, 60), (70, 140, 230), (120, 200, 90), (220, 190, 60), (180, 90, 200), (90, 200, 200),
                 (200, 90, 120), (140, 140, 140)]


MESH_CELL_M = 0.006  # the robots' meshes are drawn at this resolution: 3 mm off at most, at a tenth of the size
MESH_CACHE = Path(__file__).resolve().parents[1] / ".cache" / "recording_meshes"
MESH_CACHE_VERSION = 2
# Measured velocities and gripper widths keep a tick only where they moved by more than this since the last
# one kept (runtime/recorder.py: dead bands): far below what a plot shows; joint positions and commands keep
# every tick (limit checks differentiate them).
DQ_DEADBAND = 1e-4  # rad/s
WIDTH_DEADBAND = 1e-6  # m
POSE_TOLERANCE = 1e-6  # m, and rotation-matrix entries: a pose closer than this to the last one logged is not logged


def _mesh_colours(geometry: trimesh.Trimesh) -> np.ndarray:
    """Per-vertex RGB (uint8) of a loaded mesh: its texture sampled at the UVs, or its material's colour."""
    n = len(geometry.vertices)
    visual = geometry.visual
    material = getattr(visual, "material", None)
    colours = None
    if material is not None and getattr(visual, "uv", None) is not None and len(visual.uv) == n:
        sampled = np.asarray(material.to_color(visual.uv))
        colours = sampled if sampled.ndim == 2 else None
    if colours is None and material is not None and getattr(material, "main_color", None) is not None:
        colours = np.tile(np.asarray(material.main_color), (n, 1))
    if colours is None and getattr(visual, "vertex_colors", None) is not None and len(visual.vertex_colors) == n:
        colours = np.asarray(visual.vertex_colors)
    if colours is None:
        colours = np.full((n, 3), 255)
    return np.asarray(colours)[:, :3].astype(np.uint8)


def decimate(vertices: np.ndarray, faces: np.ndarray, normals: np.ndarray, colours: np.ndarray, cell: float
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Vertex clustering: the vertices in one cell of a `cell`-sized grid merge into their mean (their
    normals and colours too), triangles that collapse or repeat go. Keeps the faces' winding. Returns
    (positions, triangles, unit normals, colours)."""
    keys = np.floor(vertices / cell).astype(np.int64)
    _, cluster, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    cluster = cluster.ravel()

    def mean(values: np.ndarray) -> np.ndarray:
        out = np.zeros((len(counts), values.shape[1]))
        np.add.at(out, cluster, values)
        return out / counts[:, None]

    positions, mean_normals, mean_colours = mean(vertices), mean(normals), mean(colours.astype(float))
    tris = cluster[faces]
    tris = tris[(tris[:, 0] != tris[:, 1]) & (tris[:, 1] != tris[:, 2]) & (tris[:, 0] != tris[:, 2])]
    _, first = np.unique(np.sort(tris, axis=1), axis=0, return_index=True)
    tris = tris[np.sort(first)]
    used, tris = np.unique(tris, return_inverse=True)
    tris = tris.reshape(-1, 3)
    positions, mean_normals = positions[used], mean_normals[used]
    # Where a cell merged opposite faces (a thin wall), the mean normal vanishes: take the new faces' one.
    computed = np.asarray(trimesh.Trimesh(positions, tris, process=False).vertex_normals)
    length = np.linalg.norm(mean_normals, axis=1, keepdims=True)
    unit = np.where(length > 0.5, mean_normals / np.maximum(length, 1e-12), computed)
    return positions, tris, unit, np.round(mean_colours[used]).astype(np.uint8)


def _load_mesh(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(vertices, faces, vertex normals, vertex colours) of every part of a mesh file, as one."""
    loaded = trimesh.load(str(path), process=False)
    parts = list(loaded.geometry.values()) if isinstance(loaded, trimesh.Scene) else [loaded]
    parts = [p for p in parts if isinstance(p, trimesh.Trimesh) and len(p.faces)]
    if not parts:
        raise ValueError(f"{path}: no triangles")
    offsets = np.cumsum([0] + [len(p.vertices) for p in parts])[:-1]
    return (np.concatenate([np.asarray(p.vertices, dtype=float) for p in parts]),
            np.concatenate([np.asarray(p.faces) + o for p, o in zip(parts, offsets)]),
            np.concatenate([np.asarray(p.vertex_normals, dtype=float) for p in parts]),
            np.concatenate([_mesh_colours(p) for p in parts]))


@cache
def recording_mesh(path: Path, cell: float = MESH_CELL_M) -> dict[str, np.ndarray]:
    """`path` decimated for the recording: positions, normals (float32), triangles (uint32) and vertex
    colours (uint8 RGB), from the disk cache (keyed by the file's content) when it has them."""
    digest = hashlib.sha256(Path(path).read_bytes() + f"|{cell}|{MESH_CACHE_VERSION}".encode()).hexdigest()[:20]
    cached = MESH_CACHE / f"{digest}.npz"
    if cached.is_file():
        try:
            with np.load(cached) as data:
                return {k: data[k] for k in data.files}
        except (OSError, ValueError):
            pass  # a damaged cache entry: made again below
    positions, triangles, normals, colours = decimate(*_load_mesh(Path(path)), cell)
    mesh = {"positions": positions.astype(np.float32), "normals": np.asarray(normals, dtype=np.float32),
            "triangles": triangles.astype(np.uint32), "colours": colours}
    try:
        MESH_CACHE.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=MESH_CACHE, suffix=".npz.tmp")
        with os.fdopen(fd, "wb") as f:
            np.savez(f, **mesh)
        os.replace(tmp, cached)  # atomic: parallel episodes may write the same entry
    except OSError:
        pass  # a read-only checkout records all the same
    return mesh


def robot_mesh_archetype(path: Path, rgba) -> rr.Mesh3D | rr.Asset3D:
    """A robot link's visual mesh as the recording draws it (the file itself if it cannot be decimated),
    tinted by `rgba` (floats in [0, 1]; Rerun reads a colour's floats as bytes, so they are converted)."""
    if rgba is not None:
        rgba = tuple(int(round(255 * min(max(float(c), 0.0), 1.0))) for c in rgba)
    try:
        mesh = recording_mesh(Path(path))
    except Exception:  # noqa: BLE001 - a format trimesh does not read is still drawn, whole
        return rr.Asset3D(path=str(path), albedo_factor=rgba)
    return rr.Mesh3D(vertex_positions=mesh["positions"], vertex_normals=mesh["normals"],
                     triangle_indices=mesh["triangles"], vertex_colors=mesh["colours"], albedo_factor=rgba)


class SceneLogger:
    def __init__(self, recorder: Recorder, kinematics, cfg: RobotConfig, asset=None):
        self.rec = recorder
        self.kin = kinematics
        self.cfg = cfg
        self.asset = asset
        rate = cfg.controller.rate_hz
        self.scene_every = max(1, round(rate / cfg.recording.scene_hz))
        self.camera_every = max(1, round(rate / cfg.recording.camera_hz))
        self.camera_period_s = self.camera_every / rate
        self.camera_scale = cfg.recording.camera_scale
        self._last_pose: dict[str, np.ndarray] = {}
        for arm in cfg.arm_names:
            recorder.series_group(arm, [(f"/joints/{arm}/q/measured", 7), (f"/joints/{arm}/q/commanded", 7),
                                        (f"/joints/{arm}/dq/measured", 7), (f"/joints/{arm}/dq/commanded", 7),
                                        (f"/joints/{arm}/gripper_width", 1)],
                                  deadbands={f"/joints/{arm}/dq/measured": DQ_DEADBAND, f"/joints/{arm}/gripper_width": WIDTH_DEADBAND})
        if recorder.enabled:
            self._log_static()

    def _log_static(self) -> None:
        t = self.cfg.scene.table
        self.rec.log("/world/table", rr.Boxes3D(centers=[[*t.center_xy, t.top_z - t.size[2] / 2]],
                                                half_sizes=[[s / 2 for s in t.size]], colors=[(150, 120, 90)],
                                                fill_mode="solid"), static=True)
        for arm, links in self.kin.link_visuals().items():
            for link, visuals in links.items():
                for i, v in enumerate(visuals):
                    path = f"/world/robots/{arm}/{link}/visual_{i}"
                    self.rec.log(path, rr.Transform3D(translation=v.X_LG[:3, 3], quaternion=quat_xyzw(v.X_LG[:3, :3])),
                                 static=True)
                    self.rec.log(path, robot_mesh_archetype(v.mesh_path, v.rgba), static=True)
        if self.asset is not None:
            for i, piece in enumerate(self.asset.pieces):
                mesh: trimesh.Trimesh = piece.mesh()
                colour = np.array(PIECE_COLOURS[i % len(PIECE_COLOURS)], dtype=np.uint8)
                face_colours = np.tile(colour, (len(mesh.faces), 1))
                seam = getattr(piece, "seam_face_mask", None)
                if seam is not None and len(seam) == len(mesh.faces):
                    face_colours[np.asarray(seam, dtype=bool)] = (250, 250, 250)
                verts = mesh.vertices[mesh.faces].reshape(-1, 3)  # unshared vertices: per-face colours
                self.rec.log(f"/world/objects/{piece.name}/mesh",
                             rr.Mesh3D(vertex_positions=verts, vertex_colors=np.repeat(face_colours, 3, axis=0),
                                       vertex_normals=np.repeat(mesh.face_normals, 3, axis=0)), static=True)

    def tick(self, controller) -> None:
        rec = self.rec
        if not rec.enabled:
            return
        for arm in controller.arms:
            m, t = controller.measured[arm], controller.traj[arm]
            rec.group_row(arm, np.concatenate((m.q, t.q, m.dq, t.dq, (m.gripper_width,))))
        tick = controller.ticks
        if tick % self.scene_every == 0:
            for arm in controller.arms:
                m = controller.measured[arm]
                for link, X in self.kin.link_poses(arm, m.q, m.gripper_width).items():
                    self._pose(f"/world/robots/{arm}/{link}", X)
            truth = controller.backend.truth()
            if truth is not None and self.asset is not None:
                for name, X in truth.object_poses().items():
                    self._pose(f"/world/objects/{name}", X)
        if tick % self.camera_every == 0:
            for cam in controller.backend.cameras():
                if rec.sim_time - rec.last_image_time(cam) >= self.camera_period_s - 1e-9:
                    rec.image(self._recording_image(controller.backend, cam))
        rec.tick_done()

    def _pose(self, path: str, X: np.ndarray) -> None:
        """Log a pose unless it is where the last one logged put the entity."""
        last = self._last_pose.get(path)
        if last is not None and np.abs(X[:3, :4] - last).max() < POSE_TOLERANCE:
            return
        self._last_pose[path] = X[:3, :4].copy()
        self.rec.pose(path, X)

    def _recording_image(self, backend, camera: str):
        """A whole frame (colour, depth, labels) if the recording has none of `camera` yet, so that it shows
        the scene as perception sees it; then the backend's cheap colour-only image where it has one
        (the sim), else a whole frame."""
        colour_image = getattr(backend, "colour_image", None)
        if colour_image is None or self.rec.last_image_time(camera) == -np.inf:
            return backend.frame(camera)
        return colour_image(camera, self.camera_scale)
