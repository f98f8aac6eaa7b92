"""Small rigid-body helpers the skills and planners share: unit vectors, axis-angle and shortest-arc
rotations, 4x4 poses (inverse, moved, turned, interpolated), area-weighted surface samples of a mesh."""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation, Slerp


def unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def unit_or_zero(v: np.ndarray) -> np.ndarray:
    """`v` normalised, or zeros if it has (almost) no length."""
    n = float(np.linalg.norm(v))
    return v / n if n > 1e-12 else np.zeros_like(v)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """np.cross of 3-vectors (..., 3), the same products and differences, without its overhead."""
    a0, a1, a2, b0, b1, b2 = a[..., 0], a[..., 1], a[..., 2], b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def rotation_about(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues: rotation by `angle` rad about unit `axis`."""
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest rotation taking unit `a` onto unit `b` (a half turn about a perpendicular if opposite)."""
    axis = np.cross(a, b)
    s, c = np.linalg.norm(axis), float(np.dot(a, b))
    if s < 1e-9:
        if c > 0:
            return np.eye(3)
        return rotation_about(unit(np.cross(a, [1.0, 0, 0] if abs(a[0]) < 0.9 else [0, 1.0, 0])), np.pi)
    return rotation_about(axis / s, np.arctan2(s, c))


def inverse(X: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = X[:3, :3].T
    out[:3, 3] = -X[:3, :3].T @ X[:3, 3]
    return out


def translated(X: np.ndarray, offset: np.ndarray) -> np.ndarray:
    """`X` moved by `offset` (world frame)."""
    out = X.copy()
    out[:3, 3] = X[:3, 3] + offset
    return out


def turned_about(X: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    """`X` turned by `angle` rad about the line through its origin along unit `axis` (world frame)."""
    out = X.copy()
    out[:3, :3] = rotation_about(axis, angle) @ X[:3, :3]
    return out


def turn_about_z(angle: float) -> np.ndarray:
    """The 4x4 turn by `angle` rad about z."""
    X = np.eye(4)
    c, s = np.cos(angle), np.sin(angle)
    X[:2, :2] = [[c, -s], [s, c]]
    return X


def frame_with_z(z: np.ndarray) -> np.ndarray:
    """A rotation whose z axis is along `z` (its turn about z: x from world y cross z, unless z is near y)."""
    z = z / np.linalg.norm(z)
    x = np.cross([0.0, 1.0, 0.0], z) if abs(z[1]) < 0.9 else np.cross(z, [1.0, 0.0, 0.0])
    x /= np.linalg.norm(x)
    return np.c_[x, np.cross(z, x), z]


def interpolated(A: np.ndarray, B: np.ndarray, s: float) -> np.ndarray:
    """The pose the fraction `s` of the way from A to B: position along the line, orientation by slerp."""
    out = np.eye(4)
    out[:3, 3] = (1 - s) * A[:3, 3] + s * B[:3, 3]
    out[:3, :3] = Slerp([0.0, 1.0], Rotation.from_matrix([A[:3, :3], B[:3, :3]]))(s).as_matrix()
    return out


def pose_error(A: np.ndarray, B: np.ndarray) -> tuple[float, float]:
    """(distance between the frames' origins in m, angle of their relative rotation in degrees)."""
    cos = (np.trace(A[:3, :3].T @ B[:3, :3]) - 1) / 2
    return float(np.linalg.norm(A[:3, 3] - B[:3, 3])), float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))


def sample_surface(mesh, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """`n` points spread uniformly over a trimesh's surface (area-weighted faces, uniform in each
    triangle) and the normals of their faces."""
    areas = mesh.area_faces
    faces = rng.choice(len(areas), size=n, p=areas / areas.sum())
    u, v = rng.random((2, n))
    flip = u + v > 1
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    tri = mesh.triangles[faces]
    points = tri[:, 0] + u[:, None] * (tri[:, 1] - tri[:, 0]) + v[:, None] * (tri[:, 2] - tri[:, 0])
    return points, mesh.face_normals[faces]
