"""A piece's pose from what the camera sees of it (on the table before the grasp, in the hand after it:
paper eq. 2 needs the latter): register the piece's model points (its part of the imaginary shape) to
its observed cloud, by point-to-point ICP from the observed (partial) cloud onto the complete model, so
the unseen side costs nothing; with normals, only onto model points facing the same way as the observed
surface."""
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


NORMAL_WEIGHT_M = 0.01  # with normals: a correspondence costs this much per unit of normal difference


class Model:
    """A piece's model points (its part of the imaginary shape) and, optionally, their outward normals,
    with the search tree ICP matches against."""

    def __init__(self, points: np.ndarray, normals: np.ndarray | None = None) -> None:
        self.points = np.asarray(points, dtype=float)
        self.normals = None if normals is None else np.asarray(normals, dtype=float)
        self.tree = cKDTree(self.points)
        self.oriented_tree = None if self.normals is None else \
            cKDTree(np.hstack([self.points, NORMAL_WEIGHT_M * self.normals]))

    def match(self, points: np.ndarray, normals: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """(positional distance, index of the matched model point) per query point (model frame)."""
        if self.oriented_tree is None or normals is None:
            return self.tree.query(points)
        _, index = self.oriented_tree.query(np.hstack([points, NORMAL_WEIGHT_M * normals]))
        return np.linalg.norm(points - self.points[index], axis=1), index


def icp(observed: np.ndarray, model: Model, X_init: np.ndarray, iterations: int = 100, trim: float = 1.0,
        observed_normals: np.ndarray | None = None) -> tuple[np.ndarray, float]:
    """Refine X (model frame -> world) so that the observed points lie on the model. Returns X and the
    RMS distance of the best `trim` fraction of observed points to the model. With normals on both sides
    (observed ones face the camera; a visible surface's outward normal does too), a point matches model
    points that face the same way: the outside of a shell does not slide onto its inside. No trimming by
    default: the farthest points are the fracture edges, the only thing that pins a shell's turn about
    its own axis (trimmed at 0.9, an 8 deg error grew to 10 deg; untrimmed it fell to 1.4)."""
    X_inv = np.linalg.inv(X_init)  # world -> model
    rms = np.inf
    for _ in range(iterations):
        in_model = observed @ X_inv[:3, :3].T + X_inv[:3, 3]
        normals = None if observed_normals is None else observed_normals @ X_inv[:3, :3].T
        dist, index = model.match(in_model, normals)
        keep = dist <= np.quantile(dist, trim)
        step = _kabsch(in_model[keep], model.points[index[keep]])
        X_inv = step @ X_inv
        new_rms = float(np.sqrt(np.mean(dist[keep] ** 2)))
        if abs(rms - new_rms) < 1e-6:
            rms = new_rms
            break
        rms = new_rms
    return np.linalg.inv(X_inv), rms


class Plausibility:
    """What a pose must also explain, besides a small residual, when registering from scratch: the piece
    lies on the table (no model point below `floor_z`), and the model surface a camera at `viewpoint`
    would see is what it saw (front-facing model points far from every observed point count against
    it). A shell's partial view fits its flipped pose almost as well; these two cues tell them apart."""

    def __init__(self, observed: np.ndarray, floor_z: float | None = None, viewpoint: np.ndarray | None = None,
                 unexplained_m: float = 0.006) -> None:
        self.floor_z, self.viewpoint, self.unexplained_m = floor_z, viewpoint, unexplained_m
        self.observed_tree = cKDTree(observed)

    def penalty(self, X: np.ndarray, model: Model) -> float:
        """Metres added to the residual: 5 cm per fraction of points below the floor, 1 cm per fraction of
        the visible model surface left unexplained."""
        points = model.points @ X[:3, :3].T + X[:3, 3]
        out = 0.0
        if self.floor_z is not None:
            out += 0.05 * float(np.mean(points[:, 2] < self.floor_z - 0.003))
        if self.viewpoint is not None and model.normals is not None:
            facing = np.einsum("ij,ij->i", model.normals @ X[:3, :3].T, self.viewpoint - points) > 0
            if facing.any():
                dist, _ = self.observed_tree.query(points[facing])
                out += 0.01 * float(np.mean(dist > self.unexplained_m))
        return out


def half_turns(X: np.ndarray, model: Model) -> list[np.ndarray]:
    """X with the model first turned 180 deg about each of its principal axes (through its centroid): the
    poses a partial view of a near-symmetric piece confuses with X (a shell seen from above fits turned
    end for end or inside out almost as well), so the search tries them explicitly."""
    centre = model.points.mean(axis=0)
    _, _, axes = np.linalg.svd(model.points - centre, full_matrices=False)
    out = []
    for axis in axes:
        turn = np.eye(4)
        turn[:3, :3] = Rotation.from_rotvec(np.pi * axis).as_matrix()
        turn[:3, 3] = centre - turn[:3, :3] @ centre
        out.append(X @ turn)
    return out


def register(observed: np.ndarray, model: Model, X_guess: np.ndarray | None = None, starts: int = 24,
             seed: int = 0, observed_normals: np.ndarray | None = None,
             plausibility: Plausibility | None = None, keep: int = 12) -> tuple[np.ndarray, float]:
    """The model's pose in the world and its residual. With a guess: ICP from it. Without: a short ICP
    from each of `starts` rotations (centroids matched); the `keep` best scores (residual plus the
    `plausibility` penalty) are refined again, each also half-turned about the model's principal axes
    (`half_turns`), and the best score wins. On the 40 pieces of 20 novel-instance scenes the half
    turns cut the pieces registered more than 15 deg off from 10 to 5."""
    if X_guess is not None:
        return icp(observed, model, X_guess, observed_normals=observed_normals)

    def scored(X: np.ndarray, iterations: int) -> tuple[float, np.ndarray]:
        X, rms = icp(observed, model, X, iterations=iterations, observed_normals=observed_normals)
        return rms + (plausibility.penalty(X, model) if plausibility is not None else 0.0), X

    coarse = []
    for R in Rotation.random(starts, random_state=seed).as_matrix():
        X = np.eye(4)
        X[:3, :3] = R
        X[:3, 3] = observed.mean(axis=0) - R @ model.points.mean(axis=0)
        coarse.append(scored(X, 15))
    coarse.sort(key=lambda c: c[0])
    refined = [scored(Y, 30) for _, X in coarse[:keep] for Y in (X, *half_turns(X, model))]
    _, best = min(refined, key=lambda c: c[0])
    return icp(observed, model, best, observed_normals=observed_normals)


def register_near(observed: np.ndarray, model: Model, X_guess: np.ndarray, observed_normals: np.ndarray | None = None,
                  turns_deg: tuple[float, ...] = (30.0, 60.0, 90.0)) -> tuple[np.ndarray, float]:
    """ICP from the guess and from the guess turned by +-`turns_deg` about each world axis through the
    observed centroid; the lowest residual wins. For a piece that slipped in the hand: the carried guess
    is off by tens of degrees, beyond what ICP from it alone recovers."""
    centre = observed.mean(axis=0)
    starts = [X_guess]
    for axis in np.eye(3):
        for angle in turns_deg:
            for sign in (1.0, -1.0):
                turn = np.eye(4)
                turn[:3, :3] = Rotation.from_rotvec(sign * np.radians(angle) * axis).as_matrix()
                turn[:3, 3] = centre - turn[:3, :3] @ centre
                starts.append(turn @ X_guess)
    fits = [icp(observed, model, X, iterations=30, observed_normals=observed_normals) for X in starts]
    X, _ = min(fits, key=lambda f: f[1])
    return icp(observed, model, X, observed_normals=observed_normals)
