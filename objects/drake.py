"""Put asset pieces into a Drake MultibodyPlant: the only module of `objects` that imports pydrake."""
from __future__ import annotations

import numpy as np
from pydrake.geometry import AddContactMaterial, Convex, Mesh, ProximityProperties
from pydrake.math import RigidTransform
from pydrake.multibody.plant import CoulombFriction, MultibodyPlant
from pydrake.multibody.tree import RigidBody, RotationalInertia, SpatialInertia

from objects.asset import PieceAsset

PIECE_COLOURS = (
    (0.90, 0.45, 0.20, 1.0), (0.20, 0.55, 0.90, 1.0), (0.35, 0.75, 0.35, 1.0), (0.85, 0.75, 0.25, 1.0),
    (0.65, 0.40, 0.80, 1.0), (0.90, 0.35, 0.55, 1.0), (0.30, 0.75, 0.75, 1.0), (0.55, 0.55, 0.55, 1.0),
)


def add_piece(plant: MultibodyPlant, piece: PieceAsset, name: str, *, friction: float,
              model_instance=None, colour: tuple[float, float, float, float] | None = None) -> RigidBody:
    """A free rigid body `name` with the piece's mass/COM/inertia, its visual OBJ (coloured), and one
    `Convex` collision geometry per convex part, each with Coulomb friction `friction`. The body frame
    is the unbroken object's frame (see objects.asset)."""
    instance = plant.AddModelInstance(name) if model_instance is None else model_instance
    inertia = np.asarray(piece.inertia)
    rotational = RotationalInertia(inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2])
    spatial = SpatialInertia.MakeFromCentralInertia(piece.mass, np.asarray(piece.com, float), rotational)
    body = plant.AddRigidBody(name, instance, spatial)
    if colour is None:
        colour = PIECE_COLOURS[int(piece.name.rsplit("_", 1)[-1]) % len(PIECE_COLOURS)] if piece.name[-1].isdigit() else PIECE_COLOURS[0]
    plant.RegisterVisualGeometry(body, RigidTransform(), Mesh(str(piece.visual_obj)), f"{name}_visual", np.array(colour))
    properties = ProximityProperties()
    AddContactMaterial(friction=CoulombFriction(friction, friction), properties=properties)
    for j, path in enumerate(piece.collision_objs):
        plant.RegisterCollisionGeometry(body, RigidTransform(), Convex(str(path)), f"{name}_convex_{j}", properties)
    return body
