"""A RealSense RGB-D camera as a frame source: depth aligned to colour (metres), colour, the colour
stream's intrinsics, and the camera's pose in the world from its calibration file, in the same `Frame`
the sim's cameras give, so that perception runs unchanged. pyrealsense2 is imported on open only."""
from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from hw.franka.cameras import CameraSource
from hw.franka.config import RealSenseConfig
from hw.types import CameraIntrinsics, Frame

FRAME_TIMEOUT_MS = 2000


def load_calibration(path: str | Path) -> np.ndarray:
    """X_WC (4x4) from a YAML file `{X_WC: [[...], [...], [...], [0, 0, 0, 1]]}` (camera +z forward, x
    right, y down: the optical frame of the colour stream)."""
    try:
        data = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as error:
        raise ValueError(f"camera calibration {path}: cannot read ({error})") from None
    X = np.asarray((data or {}).get("X_WC") if isinstance(data, dict) else None, dtype=float)
    if X.shape != (4, 4) or not np.allclose(X[3], [0, 0, 0, 1]) or not np.allclose(X[:3, :3].T @ X[:3, :3], np.eye(3),
                                                                                    atol=1e-4):
        raise ValueError(f"camera calibration {path}: X_WC must be a 4x4 rigid transform")
    return X


class RealSenseCamera(CameraSource):
    def __init__(self, name: str, wait: Callable[[], Any], align: Any, depth_scale: float, X_WC: np.ndarray,
                 stop: Callable[[], None] = lambda: None) -> None:
        """`wait` gives the next frameset (a pipeline's or a syncer's `wait_for_frames`), `align` a
        `rs.align(rs.stream.color)`."""
        self.name, self._wait, self._align, self._scale, self._X_WC, self._stop = name, wait, align, depth_scale, X_WC, stop

    @classmethod
    def open(cls, name: str, cfg: RealSenseConfig) -> RealSenseCamera:
        import pyrealsense2 as rs

        X_WC = load_calibration(cfg.calibration)
        pipeline, config = rs.pipeline(), rs.config()
        if cfg.serial:
            config.enable_device(cfg.serial)
        config.enable_stream(rs.stream.depth, cfg.width, cfg.height, rs.format.z16, cfg.fps)
        config.enable_stream(rs.stream.color, cfg.width, cfg.height, rs.format.rgb8, cfg.fps)
        profile = pipeline.start(config)
        scale = profile.get_device().first_depth_sensor().get_depth_scale()
        return cls(name, lambda: pipeline.wait_for_frames(FRAME_TIMEOUT_MS), rs.align(rs.stream.color), scale, X_WC,
                   pipeline.stop)

    def frame(self) -> Frame:
        frames = self._align.process(self._wait())
        colour, depth = frames.get_color_frame(), frames.get_depth_frame()
        if not colour or not depth:
            raise RuntimeError(f"camera '{self.name}': the frameset lacks colour or aligned depth")
        k = colour.profile.as_video_stream_profile().get_intrinsics()
        return Frame(camera=self.name, time=frames.get_timestamp() / 1000.0,
                     rgb=np.array(colour.get_data(), dtype=np.uint8).reshape(k.height, k.width, 3),
                     depth=np.array(depth.get_data(), dtype=np.float32).reshape(k.height, k.width) * self._scale,
                     intrinsics=CameraIntrinsics(k.width, k.height, k.fx, k.fy, k.ppx, k.ppy), X_WC=self._X_WC.copy())

    def close(self) -> None:
        self._stop()
        self._stop = lambda: None
