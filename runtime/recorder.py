"""The run's Rerun recording: one `.rrd` per run, timelines `sim_time` and `step`.

Per-tick signals (joints, link and object poses) are buffered and sent as columns (`send_columns`) a
few times per simulated second: logging each value on its own costs 20-50 us a call (STACK.md), which
would be most of the controller's budget. Events and images are logged as they happen. `close()`
flushes everything, so a failed or interrupted run still leaves a complete, readable file.

Entity paths: `/world/...` (3D: robots, table, objects, cameras), `/joints/<arm>/...` (plots),
`/task/...` (state machine), `/metrics/...` (verdict)."""
from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb
from scipy.spatial.transform import Rotation

from hw.types import Frame

JOINT_NAMES = [f"q{i}" for i in range(1, 8)]
LEVEL = {"INFO": rr.TextLogLevel.INFO, "WARN": rr.TextLogLevel.WARN, "ERROR": rr.TextLogLevel.ERROR,
         "DEBUG": rr.TextLogLevel.DEBUG}


def blueprint(arms: tuple[str, ...], cameras: list[str]) -> rrb.Blueprint:
    """3D scene (without the cameras' depth/label images, which would be drawn as clouds over it), the
    camera images (colour; depth and labels are one click away), the joint plots and the task log, on
    the `sim_time` timeline."""
    plots = [rrb.TimeSeriesView(origin=f"/joints/{a}", name=f"{a} joints") for a in arms]
    cams = [rrb.Spatial2DView(origin=f"/world/cameras/{c}", name=f"camera {c}",
                              contents=["+ $origin/**", "- $origin/depth", "- $origin/labels"]) for c in cameras]
    hidden = [f"- /world/cameras/{c}/{image}" for c in cameras for image in ("depth", "labels")]
    scene = rrb.Spatial3DView(origin="/world", name="scene", contents=["+ $origin/**", *hidden])
    left = rrb.Vertical(scene, *cams, row_shares=[3] + [2] * len(cams))
    right = rrb.Vertical(*plots, rrb.TextLogView(origin="/task", name="task log"))
    return rrb.Blueprint(rrb.Horizontal(left, right, column_shares=[3, 2]), rrb.TimePanel(timeline="sim_time"),
                         collapse_panels=True)


def quat_xyzw(R: np.ndarray) -> np.ndarray:
    return Rotation.from_matrix(R).as_quat()


class Recorder:
    def __init__(self, path: Path | None, application_id: str, recording_id: str,
                 arms: tuple[str, ...], cameras: list[str], flush_every: int = 250):
        self.path = path
        self.recording_id = recording_id
        self.enabled = path is not None
        self.flush_every = flush_every
        self.step = 0
        self.sim_time = 0.0
        self._series: dict[str, tuple[list, list, list]] = defaultdict(lambda: ([], [], []))
        # Rows that several entities share (one row per tick, split into columns at flush).
        self._groups: dict[str, tuple[list[tuple[str, int]], tuple[list, list, list]]] = {}
        self._poses: dict[str, tuple[list, list, list, list]] = defaultdict(lambda: ([], [], [], []))
        self._pending = 0
        self.rec: rr.RecordingStream | None = None
        if self.enabled:
            path.parent.mkdir(parents=True, exist_ok=True)
            self.rec = rr.RecordingStream(application_id, recording_id=recording_id)
            self.rec.save(str(path), default_blueprint=blueprint(arms, cameras))
            for arm in arms:
                for kind in ("q", "dq"):
                    for src in ("measured", "commanded"):
                        self.rec.log(f"/joints/{arm}/{kind}/{src}",
                                     rr.SeriesLines(names=[f"{n} {src}" for n in JOINT_NAMES]), static=True)
                self.rec.log(f"/joints/{arm}/gripper_width", rr.SeriesLines(names=["width"]), static=True)
            self.rec.log("/world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)

    # --- time ------------------------------------------------------------------------------------
    def set_time(self, step: int, sim_time: float) -> None:
        self.step, self.sim_time = step, sim_time
        if self.rec is not None:
            self.rec.set_time("step", sequence=step)
            self.rec.set_time("sim_time", duration=sim_time)

    # --- buffered per-tick signals -------------------------------------------------------------
    def scalars(self, path: str, values: np.ndarray | float) -> None:
        if not self.enabled:
            return
        steps, times, rows = self._series[path]
        steps.append(self.step)
        times.append(self.sim_time)
        rows.append(np.atleast_1d(np.asarray(values, dtype=float)).copy())

    def series_group(self, name: str, parts: list[tuple[str, int]]) -> None:
        """Declare a row layout: `parts` are (entity path, number of values) in row order."""
        self._groups[name] = (parts, ([], [], []))

    def group_row(self, name: str, row: np.ndarray) -> None:
        """One tick's values for all the entities of a group, in one call (the per-tick hot path)."""
        if not self.enabled:
            return
        steps, times, rows = self._groups[name][1]
        steps.append(self.step)
        times.append(self.sim_time)
        rows.append(row)

    def pose(self, path: str, X: np.ndarray) -> None:
        if not self.enabled:
            return
        steps, times, ts, rs = self._poses[path]
        steps.append(self.step)
        times.append(self.sim_time)
        ts.append(X[:3, 3].copy())
        rs.append(X[:3, :3].copy())  # converted to quaternions in one batch at flush

    def tick_done(self) -> None:
        self._pending += 1
        if self._pending >= self.flush_every:
            self.flush()

    def flush(self) -> None:
        self._pending = 0
        if self.rec is None:
            return
        for path, (steps, times, rows) in self._series.items():
            if steps:
                self.rec.send_columns(path, indexes=self._indexes(steps, times),
                                      columns=rr.Scalars.columns(scalars=np.vstack(rows)))
                steps.clear(), times.clear(), rows.clear()
        for parts, (steps, times, rows) in self._groups.values():
            if steps:
                table, start = np.vstack(rows), 0
                for path, width in parts:
                    self.rec.send_columns(path, indexes=self._indexes(steps, times),
                                          columns=rr.Scalars.columns(scalars=table[:, start:start + width]))
                    start += width
                steps.clear(), times.clear(), rows.clear()
        for path, (steps, times, ts, rs) in self._poses.items():
            if steps:
                quats = Rotation.from_matrix(np.stack(rs)).as_quat()  # x, y, z, w
                self.rec.send_columns(path, indexes=self._indexes(steps, times),
                                      columns=rr.Transform3D.columns(translation=np.vstack(ts), quaternion=quats))
                steps.clear(), times.clear(), ts.clear(), rs.clear()

    @staticmethod
    def _indexes(steps: list, times: list) -> list:
        return [rr.TimeColumn("step", sequence=np.asarray(steps)), rr.TimeColumn("sim_time", duration=np.asarray(times))]

    # --- things logged when they happen -------------------------------------------------------
    def log(self, path: str, archetype, static: bool = False) -> None:
        if self.rec is not None:
            self.rec.log(path, archetype, static=static)

    def event(self, text: str, level: str = "INFO", path: str = "/task/events") -> None:
        self.log(path, rr.TextLog(text, level=LEVEL.get(level, rr.TextLogLevel.INFO)))

    def image(self, frame: Frame) -> None:
        if self.rec is None:
            return
        base = f"/world/cameras/{frame.camera}"
        k = frame.intrinsics
        self.rec.log(base, rr.Transform3D(translation=frame.X_WC[:3, 3], quaternion=quat_xyzw(frame.X_WC[:3, :3])))
        self.rec.log(base, rr.Pinhole(image_from_camera=k.matrix(), resolution=[k.width, k.height]))
        self.rec.log(f"{base}/rgb", rr.Image(frame.rgb).compress(jpeg_quality=85))
        depth = np.where(np.isfinite(frame.depth), frame.depth, 0.0).astype(np.float32)
        self.rec.log(f"{base}/depth", rr.DepthImage(depth, meter=1.0))
        if frame.labels is not None:
            self.rec.log(f"{base}/labels", rr.SegmentationImage(frame.labels.astype(np.uint16)))

    def close(self) -> None:
        if self.rec is None:
            return
        self.flush()
        self.rec.flush()
        self.rec.disconnect()
        self.rec = None
