"""`ObjectSpec`: which object to build, as named in robot.yaml's `scene.object`."""
from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from objects.categories import BOTTLE_CATEGORIES, CATEGORIES

# A graspable object's longest side: smaller, a mesh is almost surely in other units; larger, two Pandas cannot
# carry it over the 0.8 m table (the procedural benchmark's objects are 0.1-0.3 m).
MIN_EXTENT_M, MAX_EXTENT_M = 0.02, 0.5
# The object's sources, each with the fields that mean something only with it: setting one source by --set
# drops the others' fields that came from the file (runtime.config.loader).
SOURCES: dict[str, tuple[str, ...]] = {
    "category": ("category", "instance", "variant"), "file": ("file",), "piece_files": ("piece_files", "piece_poses"),
}
NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,39}$"

# Default density: real glass/ceramic is ~2400-2500 kg/m^3, but our vessel walls are 3-6 mm (thicker
# than real ware, for sturdy fragments) and the figures are solid rather than hollow; 600 kg/m^3
# gives whole objects of 0.02-0.2 kg and pieces of 0.01-0.15 kg, which a Panda hand (70 N grip,
# friction ~1) holds without slip, as the real objects of that size would be.
DEFAULT_DENSITY = 600.0


class ObjectSpec(BaseModel):
    """Exactly one of `category` (procedural), `file` (a whole mesh, fractured by us) or
    `piece_files` (already broken). Units: metres, kg/m^3. A mesh's own object may be named (`name`) and
    sized by `scale` (file units to metres) or `size_m` (its longest bounding-box side after scaling)."""

    model_config = ConfigDict(extra="forbid")

    category: str | None = None
    instance: int = Field(0, ge=0)
    seed: int = Field(0, ge=0)
    pieces: int = 2
    file: Path | None = None
    piece_files: list[Path] | None = None
    scale: float = Field(1.0, gt=0.0)
    size_m: float | None = Field(None, ge=MIN_EXTENT_M, le=MAX_EXTENT_M)
    name: str | None = Field(None, pattern=NAME_PATTERN)
    density: float = Field(DEFAULT_DENSITY, gt=0.0)
    # "bottle_cap": a bottle with a neck and a cap that fits over it (the cap-close task); bottle categories only.
    variant: Literal["fractured", "bottle_cap"] = "fractured"
    # For piece_files: optional 4x4 poses (row lists) that carry each piece file into the assembled
    # frame; without them the files are taken as already assembled.
    piece_poses: list[list[list[float]]] | None = None

    @model_validator(mode="after")
    def _check(self) -> ObjectSpec:
        given = [name for name in ("category", "file", "piece_files") if getattr(self, name) is not None]
        if len(given) != 1:
            raise ValueError(
                f"exactly one of category, file, piece_files must be given (got {', '.join(given) or 'none'})"
            )
        if self.size_m is not None and "scale" in self.model_fields_set:
            raise ValueError("give scale or size_m, not both")
        own = [name for name in ("name", "size_m") if getattr(self, name) is not None]
        if self.category is not None and own:
            raise ValueError(f"{' and '.join(own)} {'is' if len(own) == 1 else 'are'} for a mesh's object "
                             "(file or piece_files), not a category")
        if self.piece_files is not None and "pieces" in self.model_fields_set and self.pieces != len(self.piece_files):
            raise ValueError(f"pieces is {self.pieces} but there are {len(self.piece_files)} piece_files (piece files "
                             "come broken; pieces says how many to break a category or a file into)")
        if self.category is not None and self.category not in CATEGORIES:
            raise ValueError(f"unknown category {self.category!r}; known categories: {', '.join(CATEGORIES)}")
        if not 2 <= self.pieces <= 8:
            raise ValueError(f"pieces must be in [2, 8], got {self.pieces}")
        if self.piece_files is not None and len(self.piece_files) < 2:
            raise ValueError(f"piece_files needs at least 2 files, got {len(self.piece_files)}")
        if self.piece_poses is not None:
            if self.piece_files is None or len(self.piece_poses) != len(self.piece_files):
                raise ValueError("piece_poses needs piece_files and one 4x4 pose per piece file")
            if any(len(p) != 4 or any(len(row) != 4 for row in p) for p in self.piece_poses):
                raise ValueError("each of piece_poses must be a 4x4 matrix (4 rows of 4 numbers)")
        if self.variant == "bottle_cap":
            if self.category not in BOTTLE_CATEGORIES:
                raise ValueError(
                    f"variant bottle_cap needs a bottle category ({', '.join(BOTTLE_CATEGORIES)}), got {self.category!r}"
                )
            if self.pieces != 2:
                raise ValueError("variant bottle_cap has exactly 2 pieces (bottle and cap)")
        return self
