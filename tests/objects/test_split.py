import pytest

from objects import NOVEL_CATEGORIES, TRAIN_CATEGORIES, ObjectError
from objects.split import instances_in_split, split_of


@pytest.mark.parametrize("category", TRAIN_CATEGORIES)
def test_training_categories_split_exactly_60_40_per_block(category):
    labels = [split_of(category, i) for i in range(50)]
    assert labels.count("train") == 30 and labels.count("novel_instances") == 20
    assert labels == [split_of(category, i) for i in range(50)]


def test_split_depends_on_the_seed_and_not_on_anything_else():
    a = [split_of("Vase", i, split_seed=0) for i in range(40)]
    b = [split_of("Vase", i, split_seed=1) for i in range(40)]
    assert a != b


def test_novel_categories_are_test_only():
    for category in NOVEL_CATEGORIES:
        assert {split_of(category, i) for i in range(10)} == {"novel_categories"}
        assert instances_in_split(category, "train", 3) == []
        assert instances_in_split(category, "novel_categories", 3) == [0, 1, 2]


def test_instances_in_split_lists_the_right_ones():
    train = instances_in_split("Mug", "train", 6)
    assert len(train) == 6 and all(split_of("Mug", i) == "train" for i in train)
    with pytest.raises(ObjectError, match="unknown split"):
        instances_in_split("Mug", "validation", 2)
    with pytest.raises(ObjectError, match="unknown object category"):
        split_of("Chair", 0)
