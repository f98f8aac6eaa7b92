"""The Panda's cleaned mesh copy (hw/panda/meshes.py): what Drake reads instead of the wheel's folder."""
from __future__ import annotations

import numpy as np
from PIL import Image

from hw.panda.meshes import TEXTURE_MAX_PX, clean_mesh_dir
from hw.panda.model import franka_panda_dir


def test_the_texture_is_small_and_keeps_the_original_colours():
    source = franka_panda_dir() / "meshes"
    with Image.open(source / "visual" / "colors.png") as image:
        original = np.asarray(image.convert("RGB"))
    with Image.open(clean_mesh_dir(source) / "visual" / "colors.png") as image:
        small = np.asarray(image.convert("RGB"))
    assert max(small.shape[:2]) <= TEXTURE_MAX_PX < max(original.shape[:2])
    # nearest texels: every colour of the copy is one of the original's (no blends a renderer never showed)
    palette = {tuple(c) for c in original.reshape(-1, 3).tolist()}
    assert all(tuple(c) in palette for c in small.reshape(-1, 3).tolist())


def test_the_copy_names_no_missing_material_library():
    cleaned = clean_mesh_dir(franka_panda_dir() / "meshes")
    for obj in cleaned.rglob("*.obj"):
        for line in obj.read_text().splitlines():
            if line.startswith("mtllib "):
                assert (obj.parent / line.split(maxsplit=1)[1].strip()).is_file(), obj
