"""Which episode a collection seed is: seed s takes the (s mod 10)-th training category and, in it, the
(s // 10 mod K)-th of the category's first K train-split instances; the pieces' placement is drawn
from s too. So any run of consecutive seeds is balanced over the categories, and a seed names the same
episode in every folder and on every machine."""
from __future__ import annotations

from runtime.evaluate import EpisodeSpec


def collection_specs(seeds: range, instances_per_category: int) -> list[EpisodeSpec]:
    from objects.categories import TRAIN_CATEGORIES
    from objects.split import instances_in_split

    pool = {c: instances_in_split(c, "train", instances_per_category) for c in TRAIN_CATEGORIES}
    n = len(TRAIN_CATEGORIES)
    specs = []
    for seed in seeds:
        category = TRAIN_CATEGORIES[seed % n]
        specs.append(EpisodeSpec(seed, category, pool[category][(seed // n) % instances_per_category]))
    return specs
