"""A Rerun blueprint made for one failure: the scene with what the failing phase drew, the camera, the
phase's own plots (pick: gripper widths and finger-gap checks; align: the in-hand misses; assemble: the
force against the motion and the TCP lag; cap_close: the seat check) and the arms' joints, each plot
showing the failing state's span; the log of every source, its warnings alone and the
verdict; the time panel on `sim_time`, paused, its selection over the failing span. (A blueprint cannot
place the time cursor; runtime/review/viewer.py moves it to the failure once the viewer is up.)"""
from __future__ import annotations

import rerun.blueprint as rrb

from runtime.recorder import WARNING_LEVELS
from runtime.review.analysis import Review

MARGIN_S = 1.0  # the plots show this much before and after the failing span

# skill -> (plot title, entity contents) of the signals that matter in that phase
PHASE_PLOTS: dict[str, list[tuple[str, list[str]]]] = {
    "pick": [("gripper widths", ["+ /joints/*/gripper_width"]), ("finger-gap checks (mm)", ["+ /task/pick/**"])],
    "align": [("in-hand miss (mm)", ["+ /task/align/*/target_miss_mm"]),
              ("in-hand miss (deg)", ["+ /task/align/*/target_miss_deg"]), ("gripper widths", ["+ /joints/*/gripper_width"])],
    "assemble": [("force against the motion (N)", ["+ /task/assemble/*/force_against_motion_n",
                                                   "+ /task/assemble/*/force_baseline_n"]),
                 ("TCP lag (mm)", ["+ /task/assemble/*/tcp_lag_mm", "+ /task/assemble/*/tcp_lag_baseline_mm"])],
    "cap_close": [("seat check (mm)", ["+ /task/cap_close/**"]), ("gripper widths", ["+ /joints/*/gripper_width"])],
}
# skill -> what it draws in 3D besides the robots and the objects
PHASE_SCENE: dict[str, list[str]] = {
    "pick": ["/world/pick/**", "/world/plan/grasp_candidates/**"],
    "align": ["/world/plan/alignment_target/**", "/world/plan/assembly_direction"],
    "assemble": ["/world/plan/assembly_motion", "/world/events/**"],
}


def per_arm(contents: list[str], arms: list[str]) -> list[str]:
    """The `*` of an entity filter (which Rerun's filters take only as a trailing `/**`) as each arm."""
    return [c.replace("/*/", f"/{a}/") for c in contents for a in (arms if "/*/" in c else [None])]


def failure_blueprint(r: Review, arms: list[str], cameras: list[str]) -> rrb.Blueprint:
    failure = r.failure
    phase = failure.phase if failure is not None else None
    start, end = (failure.start, failure.time) if failure is not None else (0.0, r.sim_time)
    shown = rrb.VisibleTimeRange("sim_time", start=rrb.TimeRangeBoundary.absolute(seconds=max(0.0, start - MARGIN_S)),
                                 end=rrb.TimeRangeBoundary.absolute(seconds=end + MARGIN_S))
    hidden = [f"- /world/cameras/{c}/{image}" for c in cameras for image in ("depth", "labels")]
    extra = [f"+ {path}" for path in PHASE_SCENE.get(phase or "", [])]
    scene = rrb.Spatial3DView(origin="/world", name=f"scene ({phase or 'run'})",
                              contents=["+ /world/robots/**", "+ /world/objects/**", "+ /world/table",
                                        "+ /world/cameras/**", *extra, *hidden])
    cams = [rrb.Spatial2DView(origin=f"/world/cameras/{c}", name=f"camera {c}",
                              contents=["+ $origin/**", "- $origin/depth", "- $origin/labels"]) for c in cameras]
    plots = [rrb.TimeSeriesView(origin="/", contents=per_arm(contents, arms), name=title, time_ranges=shown)
             for title, contents in PHASE_PLOTS.get(phase or "", [])]
    plots += [rrb.TimeSeriesView(origin=f"/joints/{a}/q", name=f"{a} joints", time_ranges=shown) for a in arms]
    logs = rrb.Horizontal(rrb.TextLogView(origin="/", name="task log"),
                          rrb.Tabs(rrb.TextLogView(origin="/", name="warnings",
                                                   rows=rrb.TextLogRows(filter_by_log_level=WARNING_LEVELS)),
                                   rrb.TextDocumentView(origin="/metrics/verdict", name="verdict")),
                          column_shares=[3, 2])
    left = rrb.Vertical(scene, *cams, row_shares=[3] + [2] * len(cams))
    right = rrb.Vertical(*plots, logs, row_shares=[2] * len(plots) + [3])
    selection = rrb.components.AbsoluteTimeRange(min=round(start * 1e9), max=round(end * 1e9))
    return rrb.Blueprint(rrb.Horizontal(left, right, column_shares=[3, 2]),
                         rrb.TimePanel(timeline="sim_time", play_state="paused", time_selection=selection),
                         collapse_panels=True)
