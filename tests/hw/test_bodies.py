"""Free bodies from convex parts: their mass properties are those of the union at uniform density."""
from __future__ import annotations

import numpy as np
import pytest
import trimesh

from hw.sim.bodies import FreeBody, uniform_density_inertia


def test_a_box_split_in_two_has_the_whole_box_inertia(sim):
    body = sim.box_body("box", 0.06, 0.3, (0.0, 0.0, 0.0))
    M = uniform_density_inertia(body.hulls, body.mass)
    whole = trimesh.creation.box(extents=(0.06, 0.06, 0.06))
    expected = whole.moment_inertia * 0.3 / whole.volume
    assert M.get_mass() == pytest.approx(0.3)
    assert np.allclose(M.get_com(), 0.0, atol=1e-12)
    assert np.allclose(M.CalcRotationalInertia().CopyToFullMatrix3(), expected, atol=1e-10)


def test_an_offset_part_moves_the_centre_of_mass():
    small = trimesh.creation.box(extents=(0.02, 0.02, 0.02))
    big = trimesh.creation.box(extents=(0.04, 0.02, 0.02))
    big.apply_translation((0.03, 0.0, 0.0))
    M = uniform_density_inertia([small, big], 0.3)
    assert np.allclose(M.get_com(), [0.02, 0.0, 0.0])  # two thirds of the volume sits at x = 0.03


def test_bad_bodies_are_rejected_by_name():
    with pytest.raises(ValueError, match="'shard': no convex parts"):
        FreeBody("shard", [], 0.1)
    with pytest.raises(ValueError, match="'shard': mass must be positive"):
        FreeBody("shard", [trimesh.creation.box()], 0.0)
    inverted = trimesh.creation.box()
    inverted.invert()
    with pytest.raises(ValueError, match="positive volume"):
        uniform_density_inertia([inverted], 1.0)
