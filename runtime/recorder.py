"""The run's Rerun recording: one `.rrd` per run, timelines `sim_time` and `step`.

Per-tick signals (joints, link and object poses) are buffered and sent as columns (`send_columns`)
every `flush_every` ticks (5 s at 500 Hz): logging each value on its own costs 20-50 us a call
(STACK.md), which would be most of the controller's budget, and each column send costs ~0.5-1 ms
whatever its length. Events and images are logged as they happen. `close()` flushes everything, so a failed or interrupted run still leaves a
complete, readable file.

Two threads may log at once (the control loop ticks while a skill computes on its worker thread): the
buffers are kept under one lock, and as Rerun's time is per thread, everything logged as it happens is
stamped on the calling thread with the time of the latest `set_time`.

Entity paths: `/world/...` (3D: robots, table, objects, cameras), `/joints/<arm>/...` (plots),
`/task/...` (state machine), `/metrics/...` (verdict)."""
from __future__ import annotations

import threading
from collections import defaultdict
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb
from scipy.spatial.transform import Rotation

from hw.types import ColourImage, Frame

JOINT_NAMES = [f"q{i}" for i in range(1, 8)]
LEVEL = {"INFO": rr.TextLogLevel.INFO, "WARN": rr.TextLogLevel.WARN, "ERROR": rr.TextLogLevel.ERROR,
         "DEBUG": rr.TextLogLevel.DEBUG}
WARNING_LEVELS = ["WARN", "ERROR", "CRITICAL"]  # what the blueprints' "warnings" views show


def blueprint(arms: tuple[str, ...], cameras: list[str]) -> rrb.Blueprint:
    """3D scene (without the cameras' depth/label images, which would be drawn as clouds over it), the
    camera images (colour; depth and labels are one click away), the joint plots, and in tabs the log of
    every source (the task's, and the services' whose recordings the viewer merges into this one) beside
    the verdict with the assembly metrics (`/metrics/verdict`), and in a tab behind it the warnings and
    errors alone, on the `sim_time` timeline."""
    plots = [rrb.TimeSeriesView(origin=f"/joints/{a}", name=f"{a} joints") for a in arms]
    cams = [rrb.Spatial2DView(origin=f"/world/cameras/{c}", name=f"camera {c}",
                              contents=["+ $origin/**", "- $origin/depth", "- $origin/labels"]) for c in cameras]
    hidden = [f"- /world/cameras/{c}/{image}" for c in cameras for image in ("depth", "labels")]
    scene = rrb.Spatial3DView(origin="/world", name="scene", contents=["+ $origin/**", *hidden])
    left = rrb.Vertical(scene, *cams, row_shares=[3] + [2] * len(cams))
    warnings = rrb.TextLogView(origin="/", name="warnings", rows=rrb.TextLogRows(filter_by_log_level=WARNING_LEVELS))
    verdict = rrb.TextDocumentView(origin="/metrics/verdict", name="verdict")
    logs = rrb.Horizontal(rrb.TextLogView(origin="/", name="task log"), rrb.Tabs(verdict, warnings),
                          column_shares=[3, 2])
    right = rrb.Vertical(*plots, logs, row_shares=[2] * len(plots) + [3])
    return rrb.Blueprint(rrb.Horizontal(left, right, column_shares=[3, 2]), rrb.TimePanel(timeline="sim_time"),
                         collapse_panels=True)


DEPTH_UNITS_PER_M = 1000  # depth is recorded in millimetres (uint16, PNG): what a depth camera gives, 1/8 the size


def depth_archetype(depth_m: np.ndarray) -> rr.EncodedDepthImage | rr.DepthImage:
    """A depth image (metres, float; no return = NaN/inf) as the recording keeps it: millimetres in a
    16-bit PNG (lossless at that resolution; 0 where there was no return or beyond 65 m)."""
    mm = np.where(np.isfinite(depth_m), np.round(depth_m * DEPTH_UNITS_PER_M), 0.0)
    mm = np.where((mm > 0) & (mm < 65536), mm, 0).astype(np.uint16)
    return rr.DepthImage(mm, meter=DEPTH_UNITS_PER_M).compress()


def quat_xyzw(R: np.ndarray) -> np.ndarray:
    return Rotation.from_matrix(R).as_quat()


class Recorder:
    def __init__(self, path: Path | None, application_id: str, recording_id: str,
                 arms: tuple[str, ...], cameras: list[str], flush_every: int = 2500):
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
        self._deadbands: dict[str, float] = {}
        self._last_kept: dict[str, np.ndarray] = {}
        self._lock = threading.Lock()
        self._last_image_time: dict[str, float] = {}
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
        """The time of what is logged from now on, on any thread (buffered rows carry it; what is logged
        as it happens is stamped with it when logged)."""
        with self._lock:
            self.step, self.sim_time = step, sim_time

    def _stamp(self) -> None:
        """Set Rerun's time on the calling thread (it keeps one per thread). Call under the lock."""
        self.rec.set_time("step", sequence=self.step)
        self.rec.set_time("sim_time", duration=self.sim_time)

    def last_image_time(self, camera: str) -> float:
        """Sim time of the latest image logged for `camera` (-inf if none yet)."""
        return self._last_image_time.get(camera, -np.inf)

    # --- buffered per-tick signals -------------------------------------------------------------
    def scalars(self, path: str, values: np.ndarray | float) -> None:
        if not self.enabled:
            return
        row = np.atleast_1d(np.asarray(values, dtype=float)).copy()
        with self._lock:
            steps, times, rows = self._series[path]
            steps.append(self.step)
            times.append(self.sim_time)
            rows.append(row)

    def series_group(self, name: str, parts: list[tuple[str, int]], deadbands: dict[str, float] | None = None) -> None:
        """Declare a row layout: `parts` are (entity path, number of values) in row order. An entity given a
        dead band in `deadbands` keeps only the rows that moved more than it from the last one kept, with the
        row before each (so a plateau is drawn flat up to where it ends) and the last row of each flush: a
        plot of it is within twice the band of every tick's value, and a resting gripper costs nothing."""
        with self._lock:
            self._groups[name] = (parts, ([], [], []))
            self._deadbands.update(deadbands or {})

    def group_row(self, name: str, row: np.ndarray) -> None:
        """One tick's values for all the entities of a group, in one call (the per-tick hot path)."""
        if not self.enabled:
            return
        with self._lock:
            steps, times, rows = self._groups[name][1]
            steps.append(self.step)
            times.append(self.sim_time)
            rows.append(row)

    def pose(self, path: str, X: np.ndarray) -> None:
        if not self.enabled:
            return
        translation, rotation = X[:3, 3].copy(), X[:3, :3].copy()  # quaternions in one batch at flush
        with self._lock:
            steps, times, ts, rs = self._poses[path]
            steps.append(self.step)
            times.append(self.sim_time)
            ts.append(translation)
            rs.append(rotation)

    def tick_done(self) -> None:
        with self._lock:
            self._pending += 1
            if self._pending >= self.flush_every:
                self._flush()

    def flush(self) -> None:
        with self._lock:
            self._flush()

    def _flush(self) -> None:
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
                table, start, indexes = np.vstack(rows), 0, self._indexes(steps, times)
                for path, width in parts:
                    values = table[:, start:start + width]
                    start += width
                    if path in self._deadbands:
                        keep = self._deadband_rows(path, values)
                        self.rec.send_columns(path, indexes=self._indexes(np.asarray(steps)[keep], np.asarray(times)[keep]),
                                              columns=rr.Scalars.columns(scalars=values[keep]))
                        continue
                    self.rec.send_columns(path, indexes=indexes, columns=rr.Scalars.columns(scalars=values))
                steps.clear(), times.clear(), rows.clear()
        self._flush_poses()

    def _flush_poses(self) -> None:
        """All entities' rotations turned into quaternions in one batch; the entities logged at the same
        ticks (every link of a robot) share their time columns."""
        pending = [(path, buffers) for path, buffers in self._poses.items() if buffers[0]]
        if not pending:
            return
        quats = Rotation.from_matrix(np.concatenate([np.stack(rs) for _, (_, _, _, rs) in pending])).as_quat()
        shared_indexes: dict[tuple, list] = {}
        start = 0
        for path, (steps, times, ts, rs) in pending:
            key = tuple(steps)
            if key not in shared_indexes:
                shared_indexes[key] = self._indexes(steps, times)
            self.rec.send_columns(path, indexes=shared_indexes[key],
                                  columns=rr.Transform3D.columns(translation=np.vstack(ts),
                                                                 quaternion=quats[start:start + len(rs)]))
            start += len(rs)
            steps.clear(), times.clear(), ts.clear(), rs.clear()

    def _deadband_rows(self, path: str, values: np.ndarray) -> np.ndarray:
        """Which rows of `values` (this flush's, in order) `path`'s dead band keeps (see `series_group`)."""
        band, last = self._deadbands[path], self._last_kept.get(path)
        moved = np.zeros(len(values), dtype=bool)
        for i, row in enumerate(values):
            if last is None or np.abs(row - last).max() > band:
                moved[i], last = True, row
        keep = moved.copy()
        keep[:-1] |= moved[1:]  # the end of the plateau before each move
        keep[-1] = True
        self._last_kept[path] = values[-1]
        return keep

    @staticmethod
    def _indexes(steps: list, times: list) -> list:
        return [rr.TimeColumn("step", sequence=np.asarray(steps)), rr.TimeColumn("sim_time", duration=np.asarray(times))]

    # --- things logged when they happen -------------------------------------------------------
    def log(self, path: str, archetype, static: bool = False) -> None:
        with self._lock:
            if self.rec is None:
                return
            if not static:
                self._stamp()
            self.rec.log(path, archetype, static=static)

    def event(self, text: str, level: str = "INFO", path: str = "/task/events") -> None:
        self.log(path, rr.TextLog(text, level=LEVEL.get(level, rr.TextLogLevel.INFO)))

    def image(self, frame: Frame | ColourImage) -> None:
        """A camera image with its pose and intrinsics; a `Frame` also brings depth and labels."""
        if not self.enabled:
            return
        base = f"/world/cameras/{frame.camera}"
        k = frame.intrinsics
        archetypes = [
            (base, rr.Transform3D(translation=frame.X_WC[:3, 3], quaternion=quat_xyzw(frame.X_WC[:3, :3]))),
            (base, rr.Pinhole(image_from_camera=k.matrix(), resolution=[k.width, k.height])),
            (f"{base}/rgb", rr.Image(frame.rgb).compress(jpeg_quality=85)),
        ]
        if isinstance(frame, Frame):
            archetypes.append((f"{base}/depth", depth_archetype(frame.depth)))
            if frame.labels is not None:
                labels = frame.labels.astype(np.uint8 if frame.labels.max(initial=0) < 256 else np.uint16)
                archetypes.append((f"{base}/labels", rr.SegmentationImage(labels)))
        with self._lock:
            if self.rec is None:
                return
            self._stamp()
            for path, archetype in archetypes:
                self.rec.log(path, archetype)
            self._last_image_time[frame.camera] = self.sim_time

    def close(self) -> None:
        with self._lock:
            if self.rec is None:
                return
            self._flush()
            self.rec.flush()
            self.rec.disconnect()
            self.rec = None
