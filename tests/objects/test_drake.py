"""A piece pair in a minimal Drake scene (box table, lagged contact, 1 ms steps) settles on the table."""
import numpy as np
from pydrake.geometry import AddContactMaterial, Box, ProximityProperties
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, CoulombFriction, DiscreteContactApproximation
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from objects.drake import add_piece
from objects.placement import initial_poses

TABLE_TOP = 0.0


def _scene(asset):
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, time_step=1e-3)
    plant.set_discrete_contact_approximation(DiscreteContactApproximation.kLagged)
    table = ProximityProperties()
    AddContactMaterial(friction=CoulombFriction(0.8, 0.8), properties=table)
    plant.RegisterCollisionGeometry(plant.world_body(), RigidTransform([0, 0, TABLE_TOP - 0.05]), Box(1.2, 1.2, 0.1), "table", table)
    bodies = [add_piece(plant, p, p.name, friction=0.8) for p in asset.pieces]
    plant.Finalize()
    return builder.Build(), plant, bodies


def test_pieces_have_the_assets_mass_properties(statue_asset):
    _, plant, bodies = _scene(statue_asset)
    context = plant.CreateDefaultContext()
    for body, piece in zip(bodies, statue_asset.pieces):
        inertia = body.CalcSpatialInertiaInBodyFrame(context)
        assert inertia.get_mass() == piece.mass
        np.testing.assert_allclose(inertia.get_com(), piece.com, atol=1e-12)
        assert len(plant.GetCollisionGeometriesForBody(body)) == len(piece.collision_objs)


def test_piece_pair_settles_on_the_table_without_exploding(statue_asset):
    diagram, plant, bodies = _scene(statue_asset)
    simulator = Simulator(diagram)
    context = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    sides = (np.array([0.0, -0.2]), np.array([0.0, 0.2]))
    poses = initial_poses(statue_asset, np.random.default_rng(3), table_top_z=TABLE_TOP, sides=sides)
    for body, pose in zip(bodies, poses):
        plant.SetFreeBodyPose(context, body, RigidTransform(pose))
    simulator.AdvanceTo(1.5)
    for body, piece, side in zip(bodies, statue_asset.pieces, sides):
        X = plant.EvalBodyPoseInWorld(context, body)
        V = plant.EvalBodySpatialVelocityInWorld(context, body)
        assert np.linalg.norm(V.translational()) < 0.02 and np.linalg.norm(V.rotational()) < 0.5
        points = X.multiply(np.vstack([h.vertices for h in piece.collision_meshes()]).T).T
        assert TABLE_TOP - 0.002 < points[:, 2].min() < TABLE_TOP + 0.003  # resting on, not in, the table
        com = X.multiply(piece.com)
        assert np.linalg.norm(com[:2] - side) < 0.1  # stayed on its robot's side


def _register_with_renderer(piece):
    from pydrake.geometry import MakeRenderEngineVtk, RenderEngineVtkParams, Role

    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=1e-3)
    scene_graph.AddRenderer("vtk", MakeRenderEngineVtk(RenderEngineVtkParams()))
    add_piece(plant, piece, piece.name, friction=0.8)
    plant.Finalize()
    return len(scene_graph.model_inspector().GetAllGeometryIds(Role.kPerception))


def test_visual_objs_are_accepted_by_the_vtk_renderer(statue_asset, tmp_path):
    import dataclasses

    import pytest

    for piece in statue_asset.pieces:
        assert _register_with_renderer(piece) == 1
    # the same mesh without normals is what VTK rejects: the check above can fail
    lines = statue_asset.pieces[0].visual_obj.read_text().splitlines()
    stripped = [ln for ln in lines if ln.startswith("v ")] + [
        "f " + " ".join(t.split("//")[0] for t in ln.split()[1:]) for ln in lines if ln.startswith("f ")]
    bare = tmp_path / "no_normals.obj"
    bare.write_text("\n".join(stripped) + "\n")
    with pytest.raises(Exception, match="normals"):
        _register_with_renderer(dataclasses.replace(statue_asset.pieces[0], visual_obj=bare))
