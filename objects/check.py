"""What `runtime check` asks of a mesh's object before anything starts: every file read, checked and repaired
(piece files also checked to fit together), without the fracture and convex decomposition of a build. The
answer (the repair reports, or the one-line error) is kept under `<cache>/checks/` by the files' digests, so a
large scan is read once."""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from objects import loaders
from objects.build import DEFAULT_CACHE_DIR, external_inputs
from objects.cache import cache_key, file_digest
from objects.errors import ObjectError
from objects.mesh_read import existing_file
from objects.spec import ObjectSpec

CHECKS_DIR = "checks"


def check_object(spec: ObjectSpec, cache_dir: Path = DEFAULT_CACHE_DIR) -> list[dict]:
    """The repair report of each of `spec`'s files (`RepairReport.as_dict`), or ObjectError; nothing for a
    procedural object."""
    if spec.category is not None:
        return []
    files = [spec.file] if spec.file is not None else list(spec.piece_files or [])
    paths = [existing_file(p, "object file" if spec.file is not None else "piece file") for p in files]
    try:
        digests = [file_digest(p) for p in paths]
    except OSError as error:
        raise ObjectError(f"object file {error.filename} cannot be read: {error.strerror}") from error
    key = cache_key({"check": [str(p) for p in paths], "sha256": digests, "scale": spec.scale,
                     "poses": spec.piece_poses, **external_inputs(spec)})
    kept = Path(cache_dir) / CHECKS_DIR / f"{key}.json"
    try:
        answer = json.loads(kept.read_text())
    except (OSError, ValueError):
        answer = _answer(spec, paths)
        _keep(kept, answer)
    if "error" in answer:
        raise ObjectError(answer["error"])
    return answer["repair"]


def _answer(spec: ObjectSpec, paths: list[Path]) -> dict:
    try:
        if spec.file is not None:
            reports = [loaders.load_whole_solid(paths[0], spec.scale, spec.size_m)[1]]
        else:
            poses = None if spec.piece_poses is None else [np.asarray(p, dtype=float) for p in spec.piece_poses]
            reports = loaders.load_pieces(paths, poses, spec.scale, spec.size_m)[1]
    except ObjectError as error:
        return {"error": str(error)}
    return {"repair": [report.as_dict() for report in reports]}


def _keep(path: Path, answer: dict) -> None:
    """Written whole or not at all; a cache that cannot be written only costs the next check its time."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".tmp-{os.getpid()}")
        tmp.write_text(json.dumps(answer))
        os.replace(tmp, path)
    except OSError:
        pass
