"""Easy fixed scenes for the skill tests: a box broken into two halves (across y, so one half lies on each
robot's side; or across its height, so the bottom half lies seam-up), as piece files through the real
objects pipeline and the real Drake sim; and the default cell's kinematics behind a skill context."""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import trimesh

from runtime.config import load_config
from runtime.kinematics import Kinematics
from skills.context import SkillContext
from tests.skills.fake_robot import FakeController, fake_context

HALF = (0.05, 0.035, 0.05)  # x, y, z extents of each half (m): 5 cm across the fingers


@pytest.fixture(scope="module")
def cell() -> SkillContext:
    """A skill context on the default two-Panda cell's kinematics (robot.yaml), the arms at their start poses."""
    cfg = load_config(Path(__file__).resolve().parents[2] / "robot.yaml", [])
    controller = FakeController()
    for arm in cfg.arms:
        controller.measured[arm.name] = replace(controller.measured[arm.name], q=np.asarray(arm.q0, dtype=float))
    context = fake_context(controller)
    context.cfg, context.kinematics = cfg, Kinematics(cfg.arms)
    return context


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
    return _oracle_on(box_halves)


BOTTOM_TOP = (0.05, 0.05, 0.035)  # x, y, z extents of each half of the box broken across its height (m)


@pytest.fixture(scope="session")
def stacked_box_overrides(tmp_path_factory) -> list[str]:
    """--set overrides: a box broken across its height (each half upright on its robot's side: the bottom
    half seam-up, the top half seam-down), the oracle implementations, no recording."""
    folder = tmp_path_factory.mktemp("stacked_box")
    paths = []
    for k, z in enumerate((-BOTTOM_TOP[2] / 2, BOTTOM_TOP[2] / 2)):
        mesh = trimesh.creation.box(extents=BOTTOM_TOP)
        mesh.apply_translation((0.0, 0.0, z))
        paths.append(folder / f"piece_{k}.obj")
        mesh.export(paths[-1])
    return _oracle_on(paths)


def _oracle_on(pieces: list[Path]) -> list[str]:
    files = "[" + ", ".join(str(p) for p in pieces) + "]"
    return [f"scene.object={{piece_files: {files}}}", "recording.enabled=false",
            *(f"task.states.{s}.impl=oracle" for s in ("pick", "align", "assemble"))]
