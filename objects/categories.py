"""The paper's 15 object categories (Breaking Bad "everyday" subset) and which are train/novel."""
from __future__ import annotations

TRAIN_CATEGORIES: tuple[str, ...] = (
    "BeerBottle", "Bottle", "Bowl", "Mug", "PillBottle",
    "Statue", "Teapot", "ToyFigure", "Vase", "WineGlass",
)
NOVEL_CATEGORIES: tuple[str, ...] = ("Cup", "DrinkBottle", "DrinkingUtensil", "Teacup", "WineBottle")
CATEGORIES: tuple[str, ...] = TRAIN_CATEGORIES + NOVEL_CATEGORIES

# Categories with a neck that a cap can be screwed/pushed onto (the cap-close task).
BOTTLE_CATEGORIES: tuple[str, ...] = ("BeerBottle", "Bottle", "DrinkBottle", "PillBottle", "WineBottle")
