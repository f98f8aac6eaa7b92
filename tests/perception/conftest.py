"""A tiny real Drake scene for perception tests: a box and a sphere, seen by an RgbdSensor rendered
with VTK, with a label image. The `drake_scene` fixture gives the hw.types.Frame and the true geometry."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from pydrake.geometry import (Box, ClippingRange, ColorRenderCamera, DepthRange, DepthRenderCamera, GeometryInstance,
                              MakeRenderEngineVtk, PerceptionProperties, RenderCameraCore, RenderEngineVtkParams,
                              RenderLabel, Rgba, SceneGraph, Sphere)
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.sensors import CameraInfo, RgbdSensor

from hw.types import CameraIntrinsics, Frame

WIDTH, HEIGHT, FOV_Y = 640, 480, np.pi / 4


@dataclass(frozen=True)
class Scene:
    frame: Frame
    box_pose: np.ndarray  # X_WBox
    box_size: np.ndarray  # full extents
    sphere_centre: np.ndarray
    sphere_radius: float


def look_at(eye: np.ndarray, target: np.ndarray) -> np.ndarray:
    """X_WC of a camera at `eye` looking at `target` (z forward, y down, world z up)."""
    z = (target - eye) / np.linalg.norm(target - eye)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    pose = np.eye(4)
    pose[:3, :3] = np.column_stack([x, y, z])
    pose[:3, 3] = eye
    return pose


def _add(scene_graph: SceneGraph, source, pose: RigidTransform, shape, name: str, label: int) -> None:
    geometry = scene_graph.RegisterAnchoredGeometry(source, GeometryInstance(pose, shape, name))
    props = PerceptionProperties()
    props.AddProperty("label", "id", RenderLabel(label))
    props.AddProperty("phong", "diffuse", Rgba(0.7, 0.5, 0.3, 1.0))
    scene_graph.AssignRole(source, geometry, props)


def render(eye=(0.6, -0.5, 0.5), target=(0.0, 0.0, 0.05)) -> Scene:
    box_pose = RigidTransform(RollPitchYaw(0.2, -0.1, 0.6), [0.0, -0.12, 0.05])
    box_size = np.array([0.12, 0.08, 0.06])
    sphere_centre, sphere_radius = np.array([0.02, 0.12, 0.06]), 0.05
    builder = DiagramBuilder()
    scene_graph = builder.AddSystem(SceneGraph())
    scene_graph.AddRenderer("vtk", MakeRenderEngineVtk(RenderEngineVtkParams()))
    source = scene_graph.RegisterSource("test")
    _add(scene_graph, source, box_pose, Box(*box_size), "box", 1)
    _add(scene_graph, source, RigidTransform(sphere_centre), Sphere(sphere_radius), "sphere", 2)
    X_WC = look_at(np.array(eye, float), np.array(target, float))
    core = RenderCameraCore("vtk", CameraInfo(WIDTH, HEIGHT, FOV_Y), ClippingRange(0.05, 5.0), RigidTransform())
    sensor = builder.AddSystem(RgbdSensor(scene_graph.world_frame_id(), RigidTransform(X_WC),
                                          ColorRenderCamera(core, False), DepthRenderCamera(core, DepthRange(0.1, 4.0))))
    builder.Connect(scene_graph.get_query_output_port(), sensor.query_object_input_port())
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    sensor_context = sensor.GetMyContextFromRoot(context)
    depth = np.array(sensor.depth_image_32F_output_port().Eval(sensor_context).data, dtype=np.float32)[..., 0]
    labels = np.array(sensor.label_image_output_port().Eval(sensor_context).data, dtype=np.int32)[..., 0]
    rgb = np.array(sensor.color_image_output_port().Eval(sensor_context).data, dtype=np.uint8)[..., :3]
    info = CameraInfo(WIDTH, HEIGHT, FOV_Y)
    frame = Frame(camera="test", time=0.5, rgb=rgb, depth=depth,
                  intrinsics=CameraIntrinsics(WIDTH, HEIGHT, info.focal_x(), info.focal_y(),
                                              info.center_x(), info.center_y()),
                  X_WC=X_WC, labels=labels, label_names={1: "piece_0", 2: "piece_1"})
    return Scene(frame, box_pose.GetAsMatrix4(), box_size, sphere_centre, sphere_radius)


@pytest.fixture(scope="session")
def drake_scene() -> Scene:
    return render()
