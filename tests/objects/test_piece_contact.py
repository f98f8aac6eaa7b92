"""Piece files must be pieces of one object: touching along seams, not apart and not pushed into each other."""
import pytest
import trimesh

from objects import ObjectError
from objects.geometry import from_trimesh
from objects.piece_contact import check_fit


def _halves(shift: float = 0.0, push: float = 0.0) -> list:
    """Two 5 x 3.5 x 5 cm boxes side by side across y (the skills' test object), the second moved by
    `shift` away from the first or `push` into it."""
    boxes = [trimesh.creation.box((0.05, 0.035, 0.05)).apply_translation((0, y, 0)) for y in (-0.0175, 0.0175)]
    boxes[1].apply_translation((0, shift - push, 0))
    return [from_trimesh(b) for b in boxes]


def test_touching_pieces_fit():
    check_fit(_halves(), ["a.obj", "b.obj"], diagonal=0.09)
    check_fit(_halves(shift=1e-4), ["a.obj", "b.obj"], diagonal=0.09)  # 0.1 mm: within the seam tolerance
    check_fit(_halves(push=0.001), ["a.obj", "b.obj"], diagonal=0.09)  # 1 mm of 35 mm: seam noise


def test_pieces_apart_or_interpenetrating_are_refused():
    with pytest.raises(ObjectError, match=r"^piece file b.obj shares no seam with the other pieces: 20 cm from a.obj "
                                          r"at the closest \(pieces must touch within 0.18 mm\)$"):
        check_fit(_halves(shift=0.2), ["a.obj", "b.obj"], diagonal=0.09)
    with pytest.raises(ObjectError, match=r"^piece files a.obj and b.obj interpenetrate: they overlap by 80 % of the "
                                          r"smaller piece"):
        check_fit(_halves(push=0.028), ["a.obj", "b.obj"], diagonal=0.09)
