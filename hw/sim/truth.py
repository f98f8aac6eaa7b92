"""Simulator ground truth (object poses, contacts, body poses): for the verdict and the oracle only."""
from __future__ import annotations

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Body, BodyIndex, ModelInstanceIndex, RigidBody
from pydrake.systems.framework import Context

from hw.backend import Contact, GroundTruth


def body_key(plant: MultibodyPlant, body: Body, arms: dict[str, ModelInstanceIndex]) -> str:
    """The name a body goes by outside the plant: 'left/panda_hand' for robot links, the bare body name
    ('table', a piece's name) for everything else."""
    if body.model_instance() in arms.values():
        return f"{plant.GetModelInstanceName(body.model_instance())}/{body.name()}"
    return body.name()


class SimTruth(GroundTruth):
    def __init__(
        self,
        plant: MultibodyPlant,
        context: Context,
        arms: dict[str, ModelInstanceIndex],
        pieces: dict[str, RigidBody],
    ) -> None:
        self._plant = plant
        self._ctx = context
        self._arms = arms
        self._pieces = pieces
        self._by_key = {
            body_key(plant, plant.get_body(BodyIndex(i)), arms): plant.get_body(BodyIndex(i))
            for i in range(plant.num_bodies())
        }

    def object_poses(self) -> dict[str, np.ndarray]:
        return {name: body.EvalPoseInWorld(self._ctx).GetAsMatrix4() for name, body in self._pieces.items()}

    def body_pose(self, body: str) -> np.ndarray:
        if body not in self._by_key:
            raise KeyError(f"no body '{body}' in the sim (known: {sorted(self._by_key)})")
        return self._by_key[body].EvalPoseInWorld(self._ctx).GetAsMatrix4()

    def contacts(self) -> list[Contact]:
        """One entry per touching body pair, with the magnitude of the net force between them (point
        contacts and the compliant pads' hydroelastic patches alike)."""
        plant = self._plant
        results = plant.get_contact_results_output_port().Eval(self._ctx)
        net: dict[tuple[str, str], np.ndarray] = {}

        def add(body_a: Body, body_b: Body, force_on_b: np.ndarray) -> None:
            a, b = body_key(plant, body_a, self._arms), body_key(plant, body_b, self._arms)
            key = (a, b) if a <= b else (b, a)
            net[key] = net.get(key, np.zeros(3)) + (force_on_b if a <= b else -force_on_b)

        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            add(plant.get_body(info.bodyA_index()), plant.get_body(info.bodyB_index()), info.contact_force())
        if results.num_hydroelastic_contacts():
            inspector = plant.get_geometry_query_input_port().Eval(self._ctx).inspector()
            for i in range(results.num_hydroelastic_contacts()):
                info = results.hydroelastic_contact_info(i)
                surface = info.contact_surface()
                body_m = plant.GetBodyFromFrameId(inspector.GetFrameId(surface.id_M()))
                body_n = plant.GetBodyFromFrameId(inspector.GetFrameId(surface.id_N()))
                # F_Ac_W acts on the body of geometry M; the pair's force on the other body is its negative
                add(body_n, body_m, np.asarray(info.F_Ac_W().translational()))
        return [Contact(a, b, float(np.linalg.norm(f))) for (a, b), f in net.items()]
