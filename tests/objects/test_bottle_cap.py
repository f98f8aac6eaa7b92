import numpy as np
import pytest

from objects import ObjectSpec, load_asset
from objects.bottle_cap import CLEARANCE
from objects.disassembly import feasible_directions


@pytest.fixture(scope="module")
def capped(objects_cache):
    return load_asset(ObjectSpec(category="WineBottle", instance=0, variant="bottle_cap"), objects_cache)


def test_cap_fits_over_the_neck_with_a_small_clearance(capped):
    bottle, cap = (p.mesh() for p in capped.pieces)
    assert capped.kind == "bottle_cap" and capped.id == "WineBottle-0000-cap"
    assert bottle.is_watertight and cap.is_watertight
    top = bottle.vertices[:, 2].max()
    covered = bottle.vertices[bottle.vertices[:, 2] > cap.vertices[:, 2].min()]
    neck_radius = np.hypot(covered[:, 0], covered[:, 1]).max()
    bore = cap.vertices[cap.vertices[:, 2] < top]
    bore_radius = np.hypot(bore[:, 0], bore[:, 1]).min()
    assert bore_radius - neck_radius == pytest.approx(CLEARANCE, abs=2e-4)
    assert cap.vertices[:, 2].max() > top  # the closed top is above the rim
    assert capped.pieces[1].mass < capped.pieces[0].mass


def test_seating_the_cap_is_an_insertion(capped):
    probe = np.array([[0, 0, 1.0], [1, 0, 0], [0, 1, 0], [0.3, 0, 1.0], [0, 0, -1.0]])
    gt = feasible_directions(capped, moving=1, directions=probe)
    assert gt.feasible.tolist() == [True, False, False, False, False]
