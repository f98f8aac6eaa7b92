"""The pose of a piece in the hand, measured (paper eq. 2 needs only this): register the piece's model
points (its part of the imaginary shape) to what the camera sees of it, by point-to-point ICP from the
observed (partial) cloud onto the complete model, so the unseen side costs nothing."""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation


def _kabsch(source: np.ndarray, target: np.ndarray) -> np.ndarray:
    """The rigid 4x4 that best maps `source` rows onto `target` rows (least squares)."""
    cs, ct = source.mean(axis=0), target.mean(axis=0)
    u, _, vt = np.linalg.svd((source - cs).T @ (target - ct))
    d = np.sign(np.linalg.det(vt.T @ u.T))
    rotation = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    X = np.eye(4)
    X[:3, :3], X[:3, 3] = rotation, ct - rotation @ cs
    return X


def icp(observed: np.ndarray, model: np.ndarray, X_init: np.ndarray, iterations: int = 30,
        trim: float = 0.9, tree: cKDTree | None = None) -> tuple[np.ndarray, float]:
    """Refine X (model frame -> world) so that the observed points lie on the model. Returns X and the
    RMS distance of the best `trim` fraction of observed points to the model."""
    tree = tree or cKDTree(model)
    X_inv = np.linalg.inv(X_init)  # world -> model
    rms = np.inf
    for _ in range(iterations):
        in_model = observed @ X_inv[:3, :3].T + X_inv[:3, 3]
        dist, index = tree.query(in_model)
        keep = dist <= np.quantile(dist, trim)
        step = _kabsch(in_model[keep], model[index[keep]])
        X_inv = step @ X_inv
        new_rms = float(np.sqrt(np.mean(dist[keep] ** 2)))
        if abs(rms - new_rms) < 1e-6:
            rms = new_rms
            break
        rms = new_rms
    return np.linalg.inv(X_inv), rms


def register(observed: np.ndarray, model: np.ndarray, X_guess: np.ndarray | None = None,
             starts: int = 24, seed: int = 0) -> tuple[np.ndarray, float]:
    """The model's pose in the world. With a guess: ICP from it. Without: ICP from `starts` rotations
    (centroids matched), the best residual wins."""
    tree = cKDTree(model)
    if X_guess is not None:
        return icp(observed, model, X_guess, tree=tree)
    rotations = Rotation.random(starts, random_state=seed).as_matrix()
    best = (np.eye(4), np.inf)
    for R in rotations:
        X = np.eye(4)
        X[:3, :3] = R
        X[:3, 3] = observed.mean(axis=0) - R @ model.mean(axis=0)
        X, rms = icp(observed, model, X, iterations=15, tree=tree)
        if rms < best[1]:
            best = (X, rms)
    return icp(observed, model, best[0], tree=tree)
