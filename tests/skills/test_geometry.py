"""The SE(3) helpers the skills share: pose error, inverse, moves and turns, interpolation."""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from skills.geometry import frame_with_z, interpolated, inverse, pose_error, turned_about, unit_or_zero


def _pose(rotvec_deg, xyz) -> np.ndarray:
    X = np.eye(4)
    X[:3, :3] = Rotation.from_rotvec(np.radians(rotvec_deg)).as_matrix()
    X[:3, 3] = xyz
    return X


def test_pose_error_names_translation_and_rotation():
    A = np.eye(4)
    B = np.eye(4)
    B[:3, :3] = Rotation.from_euler("z", 25, degrees=True).as_matrix()
    B[:3, 3] = [0.003, -0.004, 0.0]
    dp, dq = pose_error(A, B)
    assert np.isclose(dp, 0.005) and np.isclose(dq, 25.0)
    assert np.allclose(pose_error(B, B), 0.0, atol=1e-5)


def test_inverse_undoes_a_pose():
    X = _pose((10.0, -20.0, 30.0), (0.1, 0.2, -0.3))
    assert np.allclose(inverse(X) @ X, np.eye(4)) and np.allclose(X @ inverse(X), np.eye(4))


def test_turned_about_keeps_the_origin_and_turns_by_the_angle():
    X = _pose((0.0, 0.0, 0.0), (0.5, 0.0, 0.2))
    turned = turned_about(X, np.array([1.0, 0.0, 0.0]), np.radians(40.0))
    dp, dq = pose_error(X, turned)
    assert dp == 0.0 and np.isclose(dq, 40.0)


def test_frame_with_z_is_a_rotation_with_that_z():
    for z in (np.array([0.0, 0.0, 1.0]), np.array([0.1, 0.95, 0.1]), np.array([-1.0, 0.2, 0.3])):
        R = frame_with_z(z)
        assert np.allclose(R.T @ R, np.eye(3)) and np.isclose(np.linalg.det(R), 1.0)
        assert np.allclose(R[:, 2], z / np.linalg.norm(z))


def test_interpolated_goes_from_one_pose_to_the_other():
    A, B = _pose((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)), _pose((0.0, 0.0, 90.0), (0.2, 0.0, 0.0))
    assert np.allclose(interpolated(A, B, 0.0), A) and np.allclose(interpolated(A, B, 1.0), B)
    half = interpolated(A, B, 0.5)
    assert np.allclose(half[:3, 3], [0.1, 0.0, 0.0]) and np.isclose(pose_error(A, half)[1], 45.0)


def test_unit_or_zero_leaves_a_zero_vector_alone():
    assert np.allclose(unit_or_zero(np.array([3.0, 4.0, 0.0])), [0.6, 0.8, 0.0])
    assert np.array_equal(unit_or_zero(np.zeros(3)), np.zeros(3))
