"""The RealSense source's calibration file (the frame path itself needs a device or a working
software_device harness: not yet covered here)."""
from __future__ import annotations

import numpy as np
import pytest
import yaml

from hw.franka.realsense import load_calibration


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
