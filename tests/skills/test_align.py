"""The alignment's pose error (what decides whether align corrects the grippers after the carry)."""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from skills.align import pose_error


def test_pose_error_names_translation_and_rotation():
    A = np.eye(4)
    B = np.eye(4)
    B[:3, :3] = Rotation.from_euler("z", 25, degrees=True).as_matrix()
    B[:3, 3] = [0.003, -0.004, 0.0]
    dp, dq = pose_error(A, B)
    assert np.isclose(dp, 0.005) and np.isclose(dq, 25.0)
    assert np.allclose(pose_error(B, B), 0.0, atol=1e-5)
