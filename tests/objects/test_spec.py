import pytest
from pydantic import ValidationError

from objects import ObjectSpec


def test_exactly_one_source():
    with pytest.raises(ValidationError, match="exactly one of category, file, piece_files"):
        ObjectSpec()
    with pytest.raises(ValidationError, match="exactly one of category, file, piece_files"):
        ObjectSpec(category="Mug", file="mug.obj")


def test_category_must_be_known_and_the_message_lists_them():
    with pytest.raises(ValidationError, match="unknown category 'Chair'.*WineGlass"):
        ObjectSpec(category="Chair")


def test_pieces_range_and_unknown_keys():
    with pytest.raises(ValidationError, match=r"pieces must be in \[2, 8\]"):
        ObjectSpec(category="Mug", pieces=1)
    with pytest.raises(ValidationError, match="colour"):
        ObjectSpec(category="Mug", colour="red")


def test_bottle_cap_needs_a_bottle():
    assert ObjectSpec(category="WineBottle", variant="bottle_cap").variant == "bottle_cap"
    with pytest.raises(ValidationError, match="bottle category"):
        ObjectSpec(category="Mug", variant="bottle_cap")


def test_piece_poses_need_one_4x4_per_file():
    with pytest.raises(ValidationError, match="one 4x4 pose per piece file"):
        ObjectSpec(piece_files=["a.obj", "b.obj"], piece_poses=[[[1, 0, 0, 0]] * 4])
