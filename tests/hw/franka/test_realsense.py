"""The RealSense source: its calibration file, and its frame path with no camera. pyrealsense2's
`software_device` plays the camera (a depth and a colour sensor with the intrinsics we give them), its
frames go through a real `syncer` and a real `align` into `RealSenseCamera.frame()`, exactly the calls a
device's pipeline takes."""
from __future__ import annotations

import numpy as np
import pytest
import yaml

from hw.franka.realsense import RealSenseCamera, load_calibration

rs = pytest.importorskip("pyrealsense2", reason="pyrealsense2 does not import (Debian's libusb-1.0-0 missing?)")

DEPTH_UNITS = 0.001  # m per z16 count, as a D4xx reports it


def test_a_calibration_gives_the_camera_pose(tmp_path):
    X_WC = np.eye(4)
    X_WC[:3, 3] = [0.5, 0.0, 0.8]
    path = tmp_path / "overhead.yaml"
    path.write_text(yaml.safe_dump({"X_WC": X_WC.tolist()}))
    assert np.array_equal(load_calibration(path), X_WC)


def test_a_calibration_that_is_no_rigid_transform_is_refused(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({"X_WC": (2 * np.eye(4)).tolist()}))
    with pytest.raises(ValueError, match="rigid transform"):
        load_calibration(bad)


def _intrinsics(width: int, height: int, f: float, cx: float, cy: float):
    k = rs.intrinsics()
    k.width, k.height, k.fx, k.fy, k.ppx, k.ppy = width, height, f, f, cx, cy
    k.model, k.coeffs = rs.distortion.none, [0.0] * 5
    return k


def _stream(kind, uid: int, k, bpp: int, fmt):
    s = rs.video_stream()
    s.type, s.index, s.uid, s.width, s.height, s.fps, s.bpp, s.fmt, s.intrinsics = (
        kind, 0, uid, k.width, k.height, 30, bpp, fmt, k)
    return s


class SoftwareCamera:
    """A software_device with a depth (z16) and a colour (rgb8) sensor, frames fed by hand into a syncer.
    Depth at half the colour's resolution, as a D4xx's depth and colour often differ: each depth pixel
    covers 2 x 2 colour pixels once aligned."""

    def __init__(self, colour_k, depth_k, translation=(0.0, 0.0, 0.0)) -> None:
        self.device = rs.software_device()
        self.depth_sensor, self.colour_sensor = self.device.add_sensor("Depth"), self.device.add_sensor("Color")
        self.depth_profile = self.depth_sensor.add_video_stream(_stream(rs.stream.depth, 0, depth_k, 2, rs.format.z16))
        self.colour_profile = self.colour_sensor.add_video_stream(
            _stream(rs.stream.color, 1, colour_k, 3, rs.format.rgb8))
        self.depth_sensor.add_read_only_option(rs.option.depth_units, DEPTH_UNITS)
        extrinsics = rs.extrinsics()
        extrinsics.rotation = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]  # the default is all zeros: no depth
        extrinsics.translation = list(translation)
        self.depth_profile.register_extrinsics_to(self.colour_profile, extrinsics)
        self.syncer = rs.syncer()
        self.depth_sensor.open(self.depth_profile)
        self.colour_sensor.open(self.colour_profile)
        self.depth_sensor.start(self.syncer)
        self.colour_sensor.start(self.syncer)
        self.scene: tuple[np.ndarray, np.ndarray] | None = None
        self.timestamps_ms: list[float] = []

    def show(self, depth_counts: np.ndarray, rgb: np.ndarray) -> None:
        """What the sensors see from now on."""
        self.scene = (depth_counts, rgb)

    def _feed(self) -> None:
        depth_counts, rgb = self.scene
        self.timestamps_ms.append(33.0 * (len(self.timestamps_ms) + 1))  # ms, ~30 fps from 0 (the syncer matches on these)
        for sensor, profile, image in ((self.depth_sensor, self.depth_profile, depth_counts),
                                       (self.colour_sensor, self.colour_profile, rgb)):
            frame = rs.software_video_frame()
            frame.pixels = np.ascontiguousarray(image).tobytes()
            frame.bpp = image.itemsize * (image.shape[2] if image.ndim == 3 else 1)
            frame.stride = image.shape[1] * frame.bpp
            frame.timestamp, frame.domain = self.timestamps_ms[-1], rs.timestamp_domain.hardware_clock
            frame.frame_number = len(self.timestamps_ms)
            frame.profile = profile.as_video_stream_profile()
            sensor.on_video_frame(frame)

    def wait(self):
        """The next frameset holding both streams, as a pipeline's `wait_for_frames` gives it: the sensors
        stream (one frame pair per call here) until the syncer matches a pair."""
        for _ in range(5):
            self._feed()
            frames = self.syncer.wait_for_frames(2000)
            if frames.size() == 2:
                return frames
        raise AssertionError("the syncer gave no frameset with depth and colour")

    def close(self) -> None:
        for sensor in (self.depth_sensor, self.colour_sensor):
            sensor.stop()
            sensor.close()


COLOUR_K = (64, 48, 50.0, 31.5, 23.5)  # width, height, fx = fy, cx, cy
DEPTH_K = (32, 24, 25.0, 15.5, 11.5)  # the same camera at half the resolution (pixel centres line up)


def _camera(X_WC: np.ndarray, translation=(0.0, 0.0, 0.0)) -> tuple[SoftwareCamera, RealSenseCamera]:
    soft = SoftwareCamera(_intrinsics(*COLOUR_K), _intrinsics(*DEPTH_K), translation)
    scale = soft.device.first_depth_sensor().get_depth_scale()  # what RealSenseCamera.open asks a device
    return soft, RealSenseCamera("overhead", soft.wait, rs.align(rs.stream.color), scale, X_WC, soft.close)


def _scene() -> tuple[np.ndarray, np.ndarray]:
    """A table 0.8 m away with a 0.6 m box on it and a band the sensor saw nothing in; a colour pattern."""
    depth = np.full((24, 32), 800, dtype=np.uint16)
    depth[6:14, 10:20] = 600
    depth[:, :3] = 0
    rgb = np.random.default_rng(0).integers(0, 256, (48, 64, 3), dtype=np.uint8)
    return depth, rgb


def test_a_frame_is_aligned_depth_in_metres_colour_intrinsics_and_the_calibrated_pose():
    X_WC = np.eye(4)
    X_WC[:3, :3] = [[1, 0, 0], [0, -1, 0], [0, 0, -1]]  # looking down
    X_WC[:3, 3] = [0.4, 0.0, 1.2]
    soft, camera = _camera(X_WC)
    try:
        depth, rgb = _scene()
        soft.show(depth, rgb)
        frame = camera.frame()
    finally:
        camera.close()
        camera.close()  # close twice is fine
    assert frame.camera == "overhead"
    assert frame.rgb.dtype == np.uint8 and np.array_equal(frame.rgb, rgb)
    k = frame.intrinsics
    assert (k.width, k.height, k.fx, k.cx, k.cy) == COLOUR_K and k.fy == COLOUR_K[2]
    assert frame.depth.dtype == np.float32 and frame.depth.shape == (48, 64)
    # aligned to the colour image: each depth pixel covers 2 x 2 colour pixels; z16 counts -> metres. At a
    # depth edge align draws the nearer surface over its neighbour (a pixel's footprint): compare the edges
    # with the values around them only.
    expected = np.kron(depth, np.ones((2, 2))) * DEPTH_UNITS
    padded = np.pad(expected, 1, mode="edge")
    around = np.stack([padded[1 + di:49 + di, 1 + dj:65 + dj] for di in (-1, 0, 1) for dj in (-1, 0, 1)])
    flat = (around == expected).all(axis=0)
    assert flat.mean() > 0.8
    assert np.allclose(frame.depth[flat], expected[flat], atol=1e-6), np.argwhere(~np.isclose(frame.depth, expected))[:5]
    assert np.isclose(frame.depth[:, :, None], np.moveaxis(around, 0, -1), atol=1e-6).any(axis=-1).all()
    assert frame.depth.max() == pytest.approx(0.8) and abs(np.isclose(frame.depth, 0.6).sum() - 8 * 10 * 4) <= 2 * (16 + 20) + 1
    assert (frame.depth[:, :6] == 0).all(), "no measurement must stay 0 (not a made-up depth)"
    assert np.array_equal(frame.X_WC, X_WC) and frame.X_WC is not X_WC
    assert any(frame.time == pytest.approx(t / 1000.0) for t in soft.timestamps_ms), "the frame's time (s)"
    assert frame.labels is None


@pytest.mark.parametrize("tx, empty", [(-0.048, [61, 62, 63]), (0.048, [0, 1, 2])])
def test_the_depth_is_reprojected_through_the_extrinsics(tx, empty):
    """A depth sensor 48 mm beside the colour sensor sees a wall 0.75 m away shifted by fx * tx / z =
    3.2 colour pixels: the aligned image holds the wall's depth everywhere but the 3 columns nothing maps to."""
    soft, camera = _camera(np.eye(4), translation=(tx, 0.0, 0.0))
    try:
        soft.show(np.full((24, 32), 750, dtype=np.uint16), np.zeros((48, 64, 3), np.uint8))
        frame = camera.frame()
    finally:
        camera.close()
    covered = frame.depth > 0
    assert np.allclose(frame.depth[covered], 0.75, atol=1e-6)
    assert np.flatnonzero(~covered.all(axis=0)).tolist() == empty
    assert not covered[:, empty].any()
