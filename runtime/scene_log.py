"""What the episode logs each tick: joints (every tick), robot links and objects in 3D (at
`recording.scene_hz`), camera images (at `recording.camera_hz`: after a first whole frame of each
camera, colour only at `recording.camera_scale` of its resolution, and none where a perception frame
of that camera was recorded within the period). Robots are drawn from the measured joints through the kinematic model, so the same code draws a
real robot; objects come from the simulator's ground truth where there is one."""
from __future__ import annotations

import numpy as np
import rerun as rr
import trimesh

from runtime.config.schema import RobotConfig
from runtime.recorder import Recorder, quat_xyzw

PIECE_COLOURS = [(230, 120, 60), (70, 140, 230), (120, 200, 90), (220, 190, 60), (180, 90, 200), (90, 200, 200),
                 (200, 90, 120), (140, 140, 140)]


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
        for arm in cfg.arm_names:
            recorder.series_group(arm, [(f"/joints/{arm}/q/measured", 7), (f"/joints/{arm}/q/commanded", 7),
                                        (f"/joints/{arm}/dq/measured", 7), (f"/joints/{arm}/dq/commanded", 7),
                                        (f"/joints/{arm}/gripper_width", 1)])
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
                    self.rec.log(path, rr.Asset3D(path=str(v.mesh_path), albedo_factor=v.rgba), static=True)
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
                    rec.pose(f"/world/robots/{arm}/{link}", X)
            truth = controller.backend.truth()
            if truth is not None and self.asset is not None:
                for name, X in truth.object_poses().items():
                    rec.pose(f"/world/objects/{name}", X)
        if tick % self.camera_every == 0:
            for cam in controller.backend.cameras():
                if rec.sim_time - rec.last_image_time(cam) >= self.camera_period_s - 1e-9:
                    rec.image(self._recording_image(controller.backend, cam))
        rec.tick_done()

    def _recording_image(self, backend, camera: str):
        """A whole frame (colour, depth, labels) if the recording has none of `camera` yet, so that it shows
        the scene as perception sees it; then the backend's cheap colour-only image where it has one
        (the sim), else a whole frame."""
        colour_image = getattr(backend, "colour_image", None)
        if colour_image is None or self.rec.last_image_time(camera) == -np.inf:
            return backend.frame(camera)
        return colour_image(camera, self.camera_scale)
