"""Key frames: one PNG per phase boundary and one at the failure, from the recorded camera, not blank."""
from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from runtime.cli import main
from runtime.review.analysis import review
from runtime.review.frames import CAPTION_PX, MIN_WIDTH_PX, write_frames
from runtime.review.recording import load_run

pytestmark = pytest.mark.slow


def test_frames_at_each_boundary_and_at_the_failure(align_failure, tmp_path):
    run = load_run(align_failure)
    r = review(run)
    paths = write_frames(run, r, tmp_path)
    assert [p.name.split("_", 2)[2] for p in paths] == ["enter_pick.png", "enter_align.png", "failure_in_align.png"]
    for path in paths:
        picture = np.asarray(Image.open(path).convert("RGB"), dtype=float)
        assert picture.shape[1] >= MIN_WIDTH_PX
        scene = picture[CAPTION_PX:]
        assert scene.std() > 10 and len(np.unique(scene.reshape(-1, 3), axis=0)) > 100  # a scene, not blank
    first, last = (np.asarray(Image.open(p), dtype=float)[CAPTION_PX:] for p in (paths[0], paths[-1]))
    assert np.abs(first - last).mean() > 1  # the arms moved between the start and the failure


def test_the_command_writes_them(pick_failure, tmp_path, capsys):
    assert main(["review", str(pick_failure), "--frames", str(tmp_path / "frames")]) == 0
    assert "frames: 3 PNGs" in capsys.readouterr().out
    assert len(list((tmp_path / "frames").glob("*.png"))) == 3
