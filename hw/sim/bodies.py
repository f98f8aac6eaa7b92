"""Free rigid bodies made of convex pieces (for point contact a dynamic body's mesh would be replaced by
its single convex hull, so a non-convex shape comes as a list of convex parts)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import trimesh
from pydrake.common import MemoryFile
from pydrake.geometry import Convex, InMemoryMesh
from pydrake.math import RigidTransform
from pydrake.multibody.plant import CoulombFriction, MultibodyPlant
from pydrake.multibody.tree import RigidBody, RotationalInertia, SpatialInertia, default_model_instance


@dataclass(frozen=True)
class FreeBody:
    """A body free to move: its convex parts in the body frame, its mass and where it starts."""

    name: str
    hulls: list[trimesh.Trimesh]
    mass: float
    X_WB: np.ndarray = field(default_factory=lambda: np.eye(4))
    rgba: tuple[float, float, float, float] = (0.8, 0.5, 0.2, 1.0)

    def __post_init__(self) -> None:
        if not self.hulls:
            raise ValueError(f"free body '{self.name}': no convex parts given")
        if self.mass <= 0:
            raise ValueError(f"free body '{self.name}': mass must be positive (got {self.mass})")


def _obj_text(mesh: trimesh.Trimesh) -> str:
    lines = [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in mesh.vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in mesh.faces]
    return "\n".join(lines) + "\n"


def convex_shape(mesh: trimesh.Trimesh, hint: str) -> Convex:
    return Convex(InMemoryMesh(mesh_file=MemoryFile(_obj_text(mesh), ".obj", hint)))


def uniform_density_inertia(hulls: list[trimesh.Trimesh], mass: float) -> SpatialInertia:
    """The spatial inertia about the body origin of the union of `hulls` at uniform density."""
    volumes = np.array([h.volume for h in hulls])
    if np.any(volumes <= 0):
        raise ValueError("every convex part needs a positive volume (a closed, outward-facing hull)")
    density = mass / volumes.sum()
    com = sum(density * v * h.center_mass for v, h in zip(volumes, hulls)) / mass
    I_com = np.zeros((3, 3))
    for v, h in zip(volumes, hulls):
        m_i = density * v
        d = h.center_mass - com
        I_com += h.moment_inertia * density + m_i * (d @ d * np.eye(3) - np.outer(d, d))
    return SpatialInertia.MakeFromCentralInertia(
        mass, com, RotationalInertia(I_com[0, 0], I_com[1, 1], I_com[2, 2], I_com[0, 1], I_com[0, 2], I_com[1, 2])
    )


def add_free_body(plant: MultibodyPlant, body: FreeBody) -> RigidBody:
    """Add `body` with each convex part as collision and visual geometry; its default pose is `X_WB`.
    Friction is set afterwards on every geometry of the plant (`hw.sim.scene.set_friction`)."""
    rigid = plant.AddRigidBody(body.name, default_model_instance(), uniform_density_inertia(body.hulls, body.mass))
    for i, hull in enumerate(body.hulls):
        shape = convex_shape(hull, f"{body.name}_{i}.obj")
        plant.RegisterCollisionGeometry(rigid, RigidTransform(), shape, f"{body.name}_collision_{i}", CoulombFriction(0.5, 0.5))
        plant.RegisterVisualGeometry(rigid, RigidTransform(), shape, f"{body.name}_visual_{i}", np.array(body.rgba))
    plant.SetDefaultFloatingBaseBodyPose(rigid, RigidTransform(body.X_WB))
    return rigid
