import numpy as np
import pytest
import trimesh

from objects import CATEGORIES, ObjectError
from objects.fracture import FractureSettings, fracture, seam_neighbours
from objects.shapes import make_shape


def watertight(vertices, faces) -> bool:
    return trimesh.Trimesh(vertices, faces, process=False).is_watertight


@pytest.mark.parametrize("category", CATEGORIES)
@pytest.mark.parametrize("pieces", [2, 4])
def test_pieces_are_watertight_conserve_volume_and_have_seams(category, pieces):
    solid = make_shape(category, 1)
    fragments = fracture(solid, pieces, np.random.default_rng(7))
    assert len(fragments) == pieces
    total = solid.volume()
    assert abs(sum(f.volume for f in fragments) - total) <= 1e-6 * total
    min_share = FractureSettings().min_piece_fraction / pieces
    for f in fragments:
        assert watertight(f.vertices, f.faces)
        assert f.volume >= min_share * total
        assert f.seam.any() and not f.seam.all()
    pairs = seam_neighbours(fragments)
    touched = {i for pair in pairs for i in pair}
    assert touched == set(range(pieces))


def test_seams_are_rough_not_planar():
    fragments = fracture(make_shape("Statue", 0), 2, np.random.default_rng(0))
    f = fragments[0]
    points = f.vertices[np.unique(f.faces[f.seam])]
    centred = points - points.mean(0)
    smallest_spread = np.linalg.svd(centred, compute_uv=False)[-1] / np.sqrt(len(points))
    assert smallest_spread > 1e-3  # RMS metres off the best-fit plane


def test_same_seed_same_fracture_other_seed_other_fracture():
    solid = make_shape("Mug", 0)
    a = fracture(solid, 3, np.random.default_rng(1))
    b = fracture(solid, 3, np.random.default_rng(1))
    c = fracture(solid, 3, np.random.default_rng(2))
    for fa, fb in zip(a, b):
        np.testing.assert_array_equal(fa.vertices, fb.vertices)
    assert any(len(fa.vertices) != len(fc.vertices) or not np.array_equal(fa.vertices, fc.vertices) for fa, fc in zip(a, c))


def test_bad_piece_count_is_rejected():
    with pytest.raises(ObjectError, match=r"pieces must be in \[2, 8\]"):
        fracture(make_shape("Mug", 0), 9, np.random.default_rng(0))


def test_impossible_fracture_fails_clearly():
    impossible = FractureSettings(min_piece_fraction=1.9, attempts_per_cut=3)
    with pytest.raises(ObjectError, match="fracture failed"):
        fracture(make_shape("Cup", 0), 2, np.random.default_rng(0), impossible)
