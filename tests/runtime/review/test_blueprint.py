"""The failure's blueprint (the viewer's launch is not tested: no display here), and the default one."""
from __future__ import annotations

import pytest
import rerun as rr
import rerun.blueprint as rrb

from runtime.recorder import WARNING_LEVELS, blueprint
from runtime.review.analysis import review
from runtime.review.blueprint import failure_blueprint
from runtime.review.recording import load_run
from runtime.review.viewer import cameras, save_blueprint, viewer_command

pytestmark = pytest.mark.slow


def views(part) -> list:
    """Every view under a container, depth first."""
    if isinstance(part, rrb.Container):
        return [v for child in part.contents for v in views(child)]
    return [part]


def test_a_pick_failure_gets_its_plots_scene_and_time_selection(pick_failure, tmp_path):
    run = load_run(pick_failure)
    r = review(run)
    bp = failure_blueprint(r, ["left", "right"], cameras(run))
    names = {v.name for v in views(bp.root_container)}
    assert {"gripper widths", "finger-gap checks (mm)", "left joints", "right joints", "camera overhead",
            "warnings", "verdict", "task log", "scene (pick)"} <= names
    scene = next(v for v in views(bp.root_container) if v.name == "scene (pick)")
    assert "+ /world/pick/**" in scene.contents
    selection = bp.time_panel.time_selection
    assert selection is not None
    path = save_blueprint(run, r, tmp_path / "review.rbl")
    stores = rr.chunk.RrdReader(str(path)).blueprints()
    assert [s.application_id for s in stores] == ["biassemble"]


def test_an_align_failure_plots_the_in_hand_misses(align_failure):
    run = load_run(align_failure)
    names = {v.name for v in views(failure_blueprint(review(run), ["left", "right"], ["overhead"]).root_container)}
    assert {"in-hand miss (mm)", "in-hand miss (deg)"} <= names and "finger-gap checks (mm)" not in names


def test_the_default_blueprint_shows_the_verdict_and_every_sources_warnings():
    all_views = views(blueprint(("left", "right"), ["overhead"]).root_container)
    verdict = [v for v in all_views if isinstance(v, rrb.TextDocumentView)]
    assert [str(v.origin) for v in verdict] == ["/metrics/verdict"]
    logs = [v for v in all_views if isinstance(v, rrb.TextLogView)]
    assert {str(v.origin) for v in logs} == {"/"}  # every source, not only /task
    assert {v.name for v in logs} == {"task log", "warnings"}
    assert WARNING_LEVELS == ["WARN", "ERROR", "CRITICAL"]


def test_the_viewer_listens_on_loopback_only(tmp_path):
    command = viewer_command([str(tmp_path / "recording.rrd")], tmp_path / "review.rbl", 9999)
    assert command[command.index("--bind") + 1] == "127.0.0.1" and command[-1].endswith("review.rbl")
