import numpy as np
import pytest

from objects import CATEGORIES, NOVEL_CATEGORIES, TRAIN_CATEGORIES, ObjectError
from objects.geometry import to_trimesh
from objects.shapes import make_shape


def test_category_lists_match_the_paper():
    assert len(TRAIN_CATEGORIES) == 10 and len(NOVEL_CATEGORIES) == 5 and len(set(CATEGORIES)) == 15
    assert {"Cup", "DrinkBottle", "DrinkingUtensil", "Teacup", "WineBottle"} == set(NOVEL_CATEGORIES)


@pytest.mark.parametrize("category", CATEGORIES)
def test_every_category_is_one_graspable_watertight_solid_centred_at_its_centroid(category):
    for instance in range(3):
        mesh = to_trimesh(make_shape(category, instance))
        assert mesh.is_watertight and mesh.volume > 0
        assert len(mesh.split(only_watertight=False)) == 1
        extents = mesh.extents
        assert 0.06 <= extents.max() <= 0.31, f"{category} {instance}: {extents}"
        assert extents.min() >= 0.03
        np.testing.assert_allclose(mesh.center_mass, 0.0, atol=1e-9)


@pytest.mark.parametrize("category", CATEGORIES)
def test_instances_vary_and_are_deterministic(category):
    volumes = [make_shape(category, i).volume() for i in range(4)]
    assert len({round(v, 12) for v in volumes}) == 4
    a, b = make_shape(category, 2).to_mesh64(), make_shape(category, 2).to_mesh64()
    np.testing.assert_array_equal(np.asarray(a.vert_properties), np.asarray(b.vert_properties))


def test_unknown_category_names_the_known_ones():
    with pytest.raises(ObjectError, match="unknown object category 'Chair'.*Mug"):
        make_shape("Chair", 0)
