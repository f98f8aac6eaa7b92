"""The Panda's meshes as Drake should read them: a copy of the wheel's mesh folder under `.cache/`
(keyed by the content hash of the originals, written atomically) in which OBJ files that name a
missing material library no longer do (Drake would warn about each on every load). The originals
carry vertex normals, which Drake's VTK renderer needs; a file without them is an error here."""
from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
from functools import cache
from pathlib import Path

CACHE_ROOT = Path(__file__).resolve().parents[2] / ".cache"


def _content_hash(folder: Path) -> str:
    digest = hashlib.sha256()
    for path in sorted(p for p in folder.rglob("*") if p.is_file()):
        digest.update(str(path.relative_to(folder)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def _clean_obj(src: Path) -> str:
    text = src.read_text()
    if "\nvn " not in text and not text.startswith("vn "):
        raise ValueError(f"{src}: the OBJ has no vertex normals, which Drake's VTK renderer needs")
    lines = text.splitlines()
    libraries = [line.split(maxsplit=1)[1].strip() for line in lines if line.startswith("mtllib ")]
    if all((src.parent / lib).is_file() for lib in libraries):
        return text
    return "\n".join(line for line in lines if not line.startswith(("mtllib ", "usemtl "))) + "\n"


@cache
def clean_mesh_dir(source: Path) -> Path:
    """The cleaned copy of `source` (the wheel's `franka_panda/meshes`), made on first use."""
    target = CACHE_ROOT / "panda_meshes" / _content_hash(source)
    if target.is_dir():
        return target
    target.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(dir=target.parent, prefix=".staging-"))
    try:
        for path in source.rglob("*"):
            if not path.is_file():
                continue
            out = staging / path.relative_to(source)
            out.parent.mkdir(parents=True, exist_ok=True)
            if path.suffix == ".obj":
                out.write_text(_clean_obj(path))
            else:
                shutil.copyfile(path, out)
        os.rename(staging, target)
    except OSError:
        if not target.is_dir():  # not lost a race with another process writing the same copy
            raise
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return target
