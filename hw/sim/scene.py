"""The static scene of the sim: the table, friction on every contact geometry, and the free bodies' rigid
hydroelastic surfaces for the compliant finger pads to press on."""
from __future__ import annotations

import numpy as np
from pydrake.geometry import AddRigidHydroelasticProperties, Box, ProximityProperties, RoleAssign, SceneGraph
from pydrake.math import RigidTransform
from pydrake.multibody.plant import CoulombFriction, MultibodyPlant
from pydrake.multibody.tree import RigidBody, default_model_instance

from hw.sim.config import TableConfig

TABLE_BODY = "table"
TABLE_RGBA = np.array([0.55, 0.45, 0.35, 1.0])


def add_table(plant: MultibodyPlant, table: TableConfig) -> RigidBody:
    """A box welded to the world with its top face at `table.top_z`, centred at `table.center_xy`."""
    sx, sy, sz = table.size
    body = plant.AddRigidBody(TABLE_BODY, default_model_instance())
    X_WT = RigidTransform([table.center_xy[0], table.center_xy[1], table.top_z - sz / 2])
    plant.WeldFrames(plant.world_frame(), body.body_frame(), X_WT)
    box = Box(sx, sy, sz)
    plant.RegisterCollisionGeometry(body, RigidTransform(), box, "table_collision", CoulombFriction(0.5, 0.5))
    plant.RegisterVisualGeometry(body, RigidTransform(), box, "table_visual", TABLE_RGBA)
    return body


def set_friction(plant: MultibodyPlant, scene_graph: SceneGraph, mu: float) -> int:
    """Give every proximity geometry the plant registered Coulomb friction `mu` (static = dynamic).
    Call before the diagram's context exists. Returns how many geometries were changed."""
    inspector = scene_graph.model_inspector()
    source = plant.get_source_id()
    count = 0
    for gid in inspector.GetAllGeometryIds():
        props = inspector.GetProximityProperties(gid)
        if props is None:
            continue
        updated = ProximityProperties(props)
        updated.UpdateProperty("material", "coulomb_friction", CoulombFriction(mu, mu))
        scene_graph.AssignRole(source, gid, updated, RoleAssign.kReplace)
        count += 1
    return count


def make_rigid_hydroelastic(plant: MultibodyPlant, scene_graph: SceneGraph, bodies: list[RigidBody]) -> None:
    """Give every collision geometry of `bodies` a rigid hydroelastic surface (compliant pads meet them with
    a pressure patch; everything else still meets them with point contact). Before the context exists."""
    inspector = scene_graph.model_inspector()
    source = plant.get_source_id()
    for body in bodies:
        for gid in plant.GetCollisionGeometriesForBody(body):
            updated = ProximityProperties(inspector.GetProximityProperties(gid))
            AddRigidHydroelasticProperties(updated)
            scene_graph.AssignRole(source, gid, updated, RoleAssign.kReplace)
