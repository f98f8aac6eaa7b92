"""An easy fixed scene for the skill tests: a box broken into two halves (across y, so one half lies on
each robot's side), as piece files through the real objects pipeline and the real Drake sim."""
from __future__ import annotations

from pathlib import Path

import pytest
import trimesh

HALF = (0.05, 0.035, 0.05)  # x, y, z extents of each half (m): 5 cm across the fingers


@pytest.fixture(scope="session")
def box_halves(tmp_path_factory) -> list[Path]:
    folder = tmp_path_factory.mktemp("box_halves")
    paths = []
    for k, y in enumerate((-HALF[1] / 2, HALF[1] / 2)):
        mesh = trimesh.creation.box(extents=HALF)
        mesh.apply_translation((0.0, y, 0.0))
        path = folder / f"piece_{k}.obj"
        mesh.export(path)
        paths.append(path)
    return paths


@pytest.fixture(scope="session")
def box_overrides(box_halves: list[Path]) -> list[str]:
    """--set overrides: the box on the table, the oracle implementations, no recording (speed)."""
    files = "[" + ", ".join(str(p) for p in box_halves) + "]"
    return [f"scene.object={{piece_files: {files}}}", "recording.enabled=false",
            *(f"task.states.{s}.impl=oracle" for s in ("pick", "align", "assemble"))]
