"""RGB-D cameras of the sim: RgbdSensors on the world frame, rendered headless by VTK only when a frame
is asked for (a colour + depth + label render costs ~80-100 ms).

The sensors live in their own diagram, on a twin of the simulated plant that is never stepped: a render
engine in the stepped diagram would have its geometry poses updated at every plant step (it cost 40 %
of the stepping time). Before a render the twin takes the simulated plant's positions."""
from __future__ import annotations

from typing import Callable

import numpy as np
from pydrake.geometry import (
    ClippingRange,
    ColorRenderCamera,
    DepthRange,
    DepthRenderCamera,
    MakeRenderEngineVtk,
    RenderCameraCore,
    RenderEngineVtkParams,
    SceneGraph,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant, MultibodyPlantConfig
from pydrake.systems.framework import Context, DiagramBuilder
from pydrake.systems.sensors import CameraInfo, RgbdSensor

from hw.sim.config import CameraConfig
from hw.types import CameraIntrinsics, ColourImage, Frame

RENDERER = "vtk"


def add_renderer(scene_graph: SceneGraph) -> None:
    scene_graph.AddRenderer(RENDERER, MakeRenderEngineVtk(RenderEngineVtkParams()))


def look_at_pose(position: list[float], look_at: list[float]) -> RigidTransform:
    """Camera pose X_WC looking from `position` at `look_at`: +z forward, +x right, +y down (image rows),
    with the world's +z as 'up' in the image."""
    p = np.asarray(position, dtype=float)
    forward = np.asarray(look_at, dtype=float) - p
    if np.linalg.norm(forward) < 1e-9:
        raise ValueError(f"camera position {position} and look_at {look_at} coincide")
    z = forward / np.linalg.norm(forward)
    up = np.array([0.0, 0.0, 1.0]) if abs(z[2]) < 0.999 else np.array([0.0, 1.0, 0.0])
    x = np.cross(z, up)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return RigidTransform(RotationMatrix(np.column_stack([x, y, z])), p)


def intrinsics(cam: CameraConfig) -> CameraIntrinsics:
    return _intrinsics_of(CameraInfo(cam.width, cam.height, np.radians(cam.fov_y_deg)))


def _intrinsics_of(info: CameraInfo) -> CameraIntrinsics:
    return CameraIntrinsics(info.width(), info.height(), info.focal_x(), info.focal_y(), info.center_x(),
                            info.center_y())


def scaled_colour_camera(cam: CameraConfig, scale: float) -> ColorRenderCamera:
    """`cam`'s colour camera with its resolution scaled by `scale` (same field of view, at least 16 px)."""
    near, far = cam.depth_range_m
    width, height = (max(16, round(n * scale)) for n in (cam.width, cam.height))
    info = CameraInfo(width, height, np.radians(cam.fov_y_deg))
    return ColorRenderCamera(RenderCameraCore(RENDERER, info, ClippingRange(near * 0.5, far * 1.5), RigidTransform()),
                             False)


def add_rgbd_sensor(builder: DiagramBuilder, scene_graph: SceneGraph, cam: CameraConfig) -> RgbdSensor:
    near, far = cam.depth_range_m
    core = RenderCameraCore(
        RENDERER,
        CameraInfo(cam.width, cam.height, np.radians(cam.fov_y_deg)),
        ClippingRange(near * 0.5, far * 1.5),
        RigidTransform(),
    )
    sensor = RgbdSensor(
        scene_graph.world_frame_id(),
        look_at_pose(cam.position, cam.look_at),
        ColorRenderCamera(core, False),
        DepthRenderCamera(core, DepthRange(near, far)),
    )
    sensor.set_name(f"camera_{cam.name}")
    builder.AddSystem(sensor)
    builder.Connect(scene_graph.get_query_output_port(), sensor.query_object_input_port())
    return sensor


class CameraRig:
    """The cameras of `cameras` looking at a render-only twin of the plant that `populate` builds (it must
    add the same models in the same order as the simulated plant, so that positions carry over)."""

    def __init__(
        self,
        cameras: list[CameraConfig],
        populate: Callable[[MultibodyPlant, SceneGraph], object],
        plant_config: MultibodyPlantConfig,
    ) -> None:
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlant(plant_config, builder)
        add_renderer(scene_graph)
        populate(plant, scene_graph)
        plant.Finalize()
        self._sensors = {cam.name: add_rgbd_sensor(builder, scene_graph, cam) for cam in cameras}
        self._configs = {cam.name: cam for cam in cameras}
        self._diagram = builder.Build()
        self._root = self._diagram.CreateDefaultContext()
        self._plant = plant
        self._plant_ctx = plant.GetMyMutableContextFromRoot(self._root)
        self._scene_graph = scene_graph
        self._scene_graph_ctx = scene_graph.GetMyContextFromRoot(self._root)
        self._colour_cameras: dict[tuple[str, float], ColorRenderCamera] = {}
        self.names = tuple(self._sensors)

    def render(self, camera: str, q: np.ndarray, time: float, label_names: dict[int, str]) -> Frame:
        """Render `camera` with the plant at positions `q` (the simulated plant's full position vector)."""
        if camera not in self._sensors:
            raise KeyError(f"unknown camera '{camera}' (the scene has {list(self._sensors)})")
        self._plant.SetPositions(self._plant_ctx, q)
        self._root.SetTime(time)
        sensor = self._sensors[camera]
        return _read_images(sensor, sensor.GetMyContextFromRoot(self._root), self._configs[camera], time, label_names)

    def render_colour(self, camera: str, q: np.ndarray, time: float, scale: float) -> ColourImage:
        """`camera`'s colour image alone at `scale` times its resolution, with the plant at positions `q`:
        what a recording shows between perception frames (at half the resolution ~5x cheaper than a
        full frame, whose colour, depth and label images render one after the other)."""
        if camera not in self._sensors:
            raise KeyError(f"unknown camera '{camera}' (the scene has {list(self._sensors)})")
        cam = self._configs[camera]
        key = (camera, scale)
        if key not in self._colour_cameras:
            self._colour_cameras[key] = scaled_colour_camera(cam, scale)
        render_camera = self._colour_cameras[key]
        self._plant.SetPositions(self._plant_ctx, q)
        self._root.SetTime(time)
        query = self._scene_graph.get_query_output_port().Eval(self._scene_graph_ctx)
        X_WC = look_at_pose(cam.position, cam.look_at)
        rgba = query.RenderColorImage(render_camera, self._scene_graph.world_frame_id(), X_WC).data
        return ColourImage(camera=camera, time=time, rgb=np.array(rgba[:, :, :3], dtype=np.uint8),
                           intrinsics=_intrinsics_of(render_camera.core().intrinsics()), X_WC=X_WC.GetAsMatrix4())


def _read_images(
    sensor: RgbdSensor, context: Context, cam: CameraConfig, time: float, label_names: dict[int, str]
) -> Frame:
    rgba = sensor.color_image_output_port().Eval(context).data
    depth = sensor.depth_image_32F_output_port().Eval(context).data
    labels = sensor.label_image_output_port().Eval(context).data
    return Frame(
        camera=cam.name,
        time=time,
        rgb=np.array(rgba[:, :, :3], dtype=np.uint8),
        depth=np.array(depth[:, :, 0], dtype=np.float32),
        intrinsics=intrinsics(cam),
        X_WC=look_at_pose(cam.position, cam.look_at).GetAsMatrix4(),
        labels=np.array(labels[:, :, 0], dtype=np.int32),
        label_names=label_names,
    )
