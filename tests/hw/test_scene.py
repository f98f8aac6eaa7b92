"""The static scene: the table's top where the config says, and friction on every contact geometry."""
from __future__ import annotations

import numpy as np
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.framework import DiagramBuilder

from hw.panda.model import PAD_SPHERES_XZ, add_panda
from hw.sim.bodies import add_free_body
from hw.sim.config import TableConfig
from hw.sim.scene import add_table, set_friction


def test_friction_reaches_every_proximity_geometry_and_the_table_top_is_at_top_z(sim):
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(time_step=1e-3, discrete_contact_approximation="lagged"), builder)
    add_panda(plant, "left", np.eye(4))
    table = add_table(plant, TableConfig(size=[0.8, 1.6, 0.04], center_xy=[0.1, 0.0], top_z=0.3))
    add_free_body(plant, sim.box_body("box", 0.05, 0.2, (0.1, 0.0, 0.325)))
    changed = set_friction(plant, scene_graph, 0.8)
    plant.Finalize()
    inspector = scene_graph.model_inspector()
    proximity = [g for g in inspector.GetAllGeometryIds() if inspector.GetProximityProperties(g) is not None]
    finger = len(PAD_SPHERES_XZ) + 1  # pad spheres and the finger's body box
    # 9 Panda links with one hull each, 2 fingers, the table, the box's two convex halves
    assert changed == len(proximity) == 9 + 2 * finger + 1 + 2
    for gid in proximity:
        mu = inspector.GetProximityProperties(gid).GetProperty("material", "coulomb_friction")
        assert (mu.static_friction(), mu.dynamic_friction()) == (0.8, 0.8)
    context = plant.CreateDefaultContext()
    assert np.allclose(table.EvalPoseInWorld(context).translation(), [0.1, 0.0, 0.3 - 0.02])
