"""The Panda's meshes as Drake should read them: a copy of the wheel's mesh folder under `.cache/`
(keyed by the content hash of the originals, written atomically) in which OBJ files that name a
missing material library no longer do (Drake would warn about each on every load), and whose texture is
at most `TEXTURE_MAX_PX` across. The originals carry vertex normals, which Drake's VTK renderer needs; a
file without them is an error here.

The texture is a palette of flat colours (1024 x 1024 px, 776 colours) that every textured link decodes
again: at full size that was half of a camera rig's construction, 1-2 s of every episode. At 128 px
(nearest texel) the camera's colour image differs in 0.04 % of its pixels, by at most 8 of 255; depth and
labels, all that perception reads, are the same."""
from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
from functools import cache
from pathlib import Path

from PIL import Image

CACHE_ROOT = Path(__file__).resolve().parents[2] / ".cache"
TEXTURE_MAX_PX = 128
RECIPE = f"no missing mtllib; textures <= {TEXTURE_MAX_PX} px, nearest"  # part of the copy's key


def _content_hash(folder: Path) -> str:
    digest = hashlib.sha256(RECIPE.encode())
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


def _small_texture(src: Path, out: Path) -> None:
    with Image.open(src) as image:
        if max(image.size) <= TEXTURE_MAX_PX:
            shutil.copyfile(src, out)
            return
        scale = TEXTURE_MAX_PX / max(image.size)
        size = (max(1, round(image.width * scale)), max(1, round(image.height * scale)))
        image.resize(size, Image.Resampling.NEAREST).save(out)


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
            elif path.suffix == ".png":
                _small_texture(path, out)
            else:
                shutil.copyfile(path, out)
        os.rename(staging, target)
    except OSError:
        if not target.is_dir():  # not lost a race with another process writing the same copy
            raise
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return target
