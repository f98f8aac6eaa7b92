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
        """One entry per touching body pair, with the magnitude of the net force between them."""
        results = self._plant.get_contact_results_output_port().Eval(self._ctx)
        net: dict[tuple[str, str], np.ndarray] = {}
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            a = body_key(self._plant, self._plant.get_body(info.bodyA_index()), self._arms)
            b = body_key(self._plant, self._plant.get_body(info.bodyB_index()), self._arms)
            force = info.contact_force() if a <= b else -info.contact_force()
            key = (a, b) if a <= b else (b, a)
            net[key] = net.get(key, np.zeros(3)) + force
        return [Contact(a, b, float(np.linalg.norm(f))) for (a, b), f in net.items()]
