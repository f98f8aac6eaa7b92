"""`load_asset`: an `ObjectSpec` -> a simulation-ready `AssetRecord`, built once and then served from
the content-addressed cache."""
from __future__ import annotations

import zlib
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import manifold3d as mf
import numpy as np

from objects import bottle_cap, loaders
from objects.asset import AssetRecord
from objects.cache import build_entry, cache_key, entry_dir, file_digest, is_built
from objects.decompose import DECOMPOSE_VERSION, DecompositionSettings
from objects.errors import ObjectError
from objects.fracture import FRACTURE_VERSION, FractureSettings, Fragment, fracture, seam_neighbours
from objects.mesh_read import existing_file
from objects.repair import REPAIR_VERSION, RepairSettings
from objects.shapes import SHAPE_VERSION, make_shape
from objects.spec import MAX_EXTENT_M, MIN_EXTENT_M, ObjectSpec
from objects.split import split_of
from objects.store import record_from_entry, write_pieces

DEFAULT_CACHE_DIR = Path(".cache/objects")
# An asset's fragments and, for a user's mesh, what the repair of each file took (record.json's "repair").
Made = tuple[list[Fragment], list[dict]]


@dataclass(frozen=True)
class BuildPlan:
    """Everything that decides an asset's bytes (hashed into the key) and how to make its fragments."""

    asset_id: str
    category: str
    split: str
    kind: str
    source: str
    inputs: dict
    make_fragments: Callable[[], Made]


def _fracture_rng(*parts: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([*parts, 0xF2AC]))


def _scaled(solid: mf.Manifold, scale: float) -> mf.Manifold:
    return solid if scale == 1.0 else solid.scale((scale, scale, scale))


def external_inputs(spec: ObjectSpec) -> dict:
    """What shapes a user's mesh besides its bytes: the loader, the repair, the sizes accepted and the one asked."""
    return {"loader": loaders.LOADER_VERSION, "repair": [REPAIR_VERSION, asdict(RepairSettings())],
            "extent_m": [MIN_EXTENT_M, MAX_EXTENT_M], "size_m": spec.size_m}


def plan_build(spec: ObjectSpec, fracture_settings: FractureSettings = FractureSettings(),
               decomposition: DecompositionSettings = DecompositionSettings()) -> BuildPlan:
    common = {
        "pieces": spec.pieces, "seed": spec.seed, "scale": spec.scale, "density": spec.density,
        "fracture": [FRACTURE_VERSION, asdict(fracture_settings)],
        "decomposition": [DECOMPOSE_VERSION, decomposition.as_dict()],
    }
    if spec.category is not None and spec.variant == "bottle_cap":
        return BuildPlan(
            asset_id=f"{spec.category}-{spec.instance:04d}-cap", category=spec.category,
            split=split_of(spec.category, spec.instance), kind="bottle_cap", source="procedural",
            inputs={**common, "seed": 0, "variant": "bottle_cap", "category": spec.category, "instance": spec.instance,
                    "shape": SHAPE_VERSION, "cap": bottle_cap.CAP_VERSION},
            make_fragments=lambda: (bottle_cap.bottle_and_cap(spec.category, spec.instance, spec.scale), []),
        )
    if spec.category is not None:
        category, instance = spec.category, spec.instance
        return BuildPlan(
            asset_id=f"{category}-{instance:04d}-s{spec.seed}-p{spec.pieces}", category=category,
            split=split_of(category, instance), kind="fractured", source="procedural",
            inputs={**common, "category": category, "instance": instance, "shape": SHAPE_VERSION},
            make_fragments=lambda: (fracture(
                _scaled(make_shape(category, instance), spec.scale), spec.pieces,
                _fracture_rng(zlib.crc32(category.encode()), instance, spec.seed, spec.pieces), fracture_settings), []),
        )
    if spec.file is not None:
        path = existing_file(spec.file, "object file")
        digest, name = file_digest(path), spec.name or path.stem

        def whole() -> Made:
            solid, report = loaders.load_whole_solid(path, spec.scale, spec.size_m)
            rng = _fracture_rng(int(digest[:8], 16), 0, spec.seed, spec.pieces)
            return fracture(solid, spec.pieces, rng, fracture_settings), [report.as_dict()]

        return BuildPlan(
            asset_id=f"file-{name}-{digest[:8]}-s{spec.seed}-p{spec.pieces}", category=name,
            split="external", kind="fractured", source=str(path),
            inputs={**common, **external_inputs(spec), "file_sha256": digest, "suffix": path.suffix.lower()},
            make_fragments=whole,
        )
    paths = [existing_file(p, "piece file") for p in spec.piece_files or []]
    digests = [file_digest(p) for p in paths]
    poses = None if spec.piece_poses is None else [np.asarray(p, dtype=float) for p in spec.piece_poses]
    combined = cache_key({"pieces": digests})
    layout = loaders.breaking_bad_location(paths[0])
    if spec.name is not None:
        category, asset_id = spec.name, f"pieces-{spec.name}-{combined[:8]}"
    elif layout is not None:  # <category>/<shape>/fractured_<k>/piece_<i>.obj
        category, asset_id = layout[0], f"bb-{layout[0]}-{layout[1]}-f{layout[2]}-{combined[:8]}"
    else:
        category, asset_id = paths[0].parent.name, f"pieces-{paths[0].parent.name or 'files'}-{combined[:8]}"

    def broken() -> Made:
        fragments, reports = loaders.load_piece_fragments(paths, poses, spec.scale, spec.size_m)
        return fragments, [report.as_dict() for report in reports]

    return BuildPlan(
        asset_id=asset_id, category=category,
        split="external", kind="fractured", source=", ".join(str(p) for p in paths),
        inputs={**common, **external_inputs(spec), "pieces": len(paths), "seed": 0, "piece_sha256": digests,
                "poses": spec.piece_poses, "suffixes": [p.suffix.lower() for p in paths]},
        make_fragments=broken,
    )


def asset_key(plan: BuildPlan) -> str:
    """The cache key: the inputs plus the id (same bytes under another name is another asset)."""
    return cache_key({**plan.inputs, "id": plan.asset_id})


def load_asset(spec: ObjectSpec, cache_dir: Path = DEFAULT_CACHE_DIR) -> AssetRecord:
    """Build `spec` (shape, fracture, convex decomposition, mass properties) or load it from the cache."""
    plan = plan_build(spec)
    key = asset_key(plan)
    if is_built(cache_dir, key):
        return record_from_entry(entry_dir(cache_dir, key))
    decomposition = DecompositionSettings()

    def write(directory: Path) -> dict:
        fragments, repairs = plan.make_fragments()
        return {
            "id": plan.asset_id, "category": plan.category, "instance": spec.instance if spec.category else 0,
            "seed": spec.seed, "split": plan.split, "kind": plan.kind, "source": plan.source, "cache_key": key,
            "inputs": plan.inputs,
            "neighbours": [[0, 1]] if plan.kind == "bottle_cap" else [list(pair) for pair in seam_neighbours(fragments)],
            "pieces": write_pieces(directory, fragments, spec.density, decomposition),
            **({"repair": repairs} if plan.split == "external" else {}),
        }

    try:
        return record_from_entry(build_entry(cache_dir, key, write))
    except ObjectError as error:
        raise ObjectError(f"{plan.asset_id}: {error}") from error
