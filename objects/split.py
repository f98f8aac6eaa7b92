"""The train / novel-instance / novel-category split, reproducible from a seed.

Training categories: instances are taken in blocks of five; in each block a seeded permutation marks
three as `train` and two as `novel_instances` (the paper's 60/40), so any first 5k instances split
exactly 60/40 and the split of an instance never depends on how many are built. Novel categories are
test-only (`novel_categories`). The split depends on the shape (category, instance), not on the
fracture seed: the same shape broken another way stays on the same side.
"""
from __future__ import annotations

import zlib

import numpy as np

from objects.categories import NOVEL_CATEGORIES, TRAIN_CATEGORIES
from objects.errors import ObjectError

SPLIT_SEED = 0
SPLITS: tuple[str, ...] = ("train", "novel_instances", "novel_categories", "external")
_BLOCK, _TRAIN_PER_BLOCK = 5, 3


def split_of(category: str, instance: int, split_seed: int = SPLIT_SEED) -> str:
    if category in NOVEL_CATEGORIES:
        return "novel_categories"
    if category not in TRAIN_CATEGORIES:
        raise ObjectError(f"unknown object category {category!r}; known categories: {', '.join(TRAIN_CATEGORIES + NOVEL_CATEGORIES)}")
    block, slot = divmod(int(instance), _BLOCK)
    rng = np.random.default_rng([zlib.crc32(category.encode()), block, split_seed])
    return "train" if rng.permutation(_BLOCK)[slot] < _TRAIN_PER_BLOCK else "novel_instances"


def instances_in_split(category: str, split: str, count: int, split_seed: int = SPLIT_SEED) -> list[int]:
    """The first `count` instance indices of `category` that fall in `split`."""
    if split not in SPLITS[:3]:
        raise ObjectError(f"unknown split {split!r}; expected one of {', '.join(SPLITS[:3])}")
    found: list[int] = []
    instance = 0
    while len(found) < count:
        if split_of(category, instance, split_seed) == split:
            found.append(instance)
        elif category in NOVEL_CATEGORIES:
            return []
        instance += 1
    return found
