"""A piece's pose from what the camera sees of it (on the table before the grasp, in the hand after it:
paper eq. 2 needs the latter): register the piece's model points (its part of the imaginary shape) to
its observed cloud, by point-to-point ICP from the observed (partial) cloud onto the complete model, so
the unseen side costs nothing; with normals, only onto model points facing the same way as the observed
surface.

Speed: every ICP here runs on a batch of poses at once ((S, N, 3) arrays, one k-d tree query and one
batched SVD per iteration for all of them), and the search from scratch thins both clouds while it only
ranks candidates and takes point-to-plane steps there (they settle in a few iterations, where
point-to-point ICP crawls along the surface for tens); the pose it returns is refined point-to-point on
the whole observed cloud. Nearly all the time is k-d tree queries (about 1 us each here): the number of
points matched per iteration, times the iterations, is the cost to watch."""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

NORMAL_WEIGHT_M = 0.01  # with normals: a correspondence costs this much per unit of normal difference
CONVERGED_M = 1e-6  # ICP stops once its RMS residual changes less than this between iterations


def _rigid(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    """(S, 4, 4) rigid transforms from (S, 3, 3) rotations and (S, 3) translations."""
    X = np.zeros((len(rotation), 4, 4))
    X[:, :3, :3], X[:, :3, 3], X[:, 3, 3] = rotation, translation, 1.0
    return X


def _invert(X: np.ndarray) -> np.ndarray:
    """The inverses of (S, 4, 4) rigid transforms."""
    Rt = X[:, :3, :3].transpose(0, 2, 1)
    return _rigid(Rt, -np.einsum("sij,sj->si", Rt, X[:, :3, 3]))


def _apply(X: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(S, N, 3): (N, 3) points moved by each of the (S, 4, 4) transforms."""
    return points @ X[:, :3, :3].transpose(0, 2, 1) + X[:, None, :3, 3]


def _kabsch(source: np.ndarray, target: np.ndarray) -> np.ndarray:
    """(S, 4, 4): per batch entry, the rigid transform that best maps the (S, N, 3) `source` rows onto the
    `target` rows (least squares)."""
    cs, ct = source.mean(axis=1), target.mean(axis=1)
    u, _, vt = np.linalg.svd((source - cs[:, None]).transpose(0, 2, 1) @ (target - ct[:, None]))
    v, ut = vt.transpose(0, 2, 1), u.transpose(0, 2, 1)
    flip = np.ones((len(source), 3))
    flip[:, 2] = np.sign(np.linalg.det(v @ ut))
    rotation = (v * flip[:, None, :]) @ ut
    return _rigid(rotation, ct - np.einsum("sij,sj->si", rotation, cs))


def _plane_step(source: np.ndarray, target: np.ndarray, target_normals: np.ndarray) -> np.ndarray:
    """(S, 4, 4): per batch entry, the rigid motion (linearised, one Gauss-Newton step) that best moves
    the (S, N, 3) `source` rows onto the planes through the `target` rows with `target_normals`
    (point-to-plane). It settles in a few iterations where point-to-point ICP crawls; the search ranks
    candidates with it, and the pose it returns is still refined point-to-point, which the fracture edges
    pin (`icp`)."""
    jacobian = np.concatenate([np.cross(source, target_normals), target_normals], axis=-1)  # (S, N, 6)
    residual = np.einsum("sni,sni->sn", source - target, target_normals)
    normal_matrix = jacobian.transpose(0, 2, 1) @ jacobian
    normal_matrix += 1e-9 * np.eye(6) * np.einsum("sii->s", normal_matrix)[:, None, None]
    x = np.linalg.solve(normal_matrix, -np.einsum("sni,sn->si", jacobian, residual)[..., None])[..., 0]
    return _rigid(Rotation.from_rotvec(x[:, :3]).as_matrix(), x[:, 3:])


class Model:
    """A piece's model points (its part of the imaginary shape) and, optionally, their outward normals,
    with the search trees ICP matches against and the principal axes the search turns it about."""

    def __init__(self, points: np.ndarray, normals: np.ndarray | None = None) -> None:
        self.points = np.asarray(points, dtype=float)
        self.normals = None if normals is None else np.asarray(normals, dtype=float)

    @cached_property
    def tree(self) -> cKDTree:
        return cKDTree(self.points)

    @cached_property
    def oriented_tree(self) -> cKDTree | None:
        return None if self.normals is None else cKDTree(np.hstack([self.points, NORMAL_WEIGHT_M * self.normals]))

    def thinned(self, every: int) -> Model:
        """Every `every`-th model point (kept: its trees are built once): a coarser, faster model to
        rank candidate poses against."""
        if every == 1:
            return self
        cache = self.__dict__.setdefault("_thinned", {})
        if every not in cache:
            cache[every] = Model(self.points[::every], None if self.normals is None else self.normals[::every])
        return cache[every]

    @cached_property
    def centre(self) -> np.ndarray:
        return self.points.mean(axis=0)

    @cached_property
    def principal_axes(self) -> np.ndarray:
        """(3, 3): the rows are the axes, the longest first."""
        return np.linalg.svd(self.points - self.centre, full_matrices=False)[2]

    def match(self, points: np.ndarray, normals: np.ndarray | None, eps: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """(positional distance, index of the matched model point) per query point (model frame). With
        `eps` > 0, a match may be up to 1 + `eps` times farther than the nearest (much faster for points
        far from the model)."""
        if self.oriented_tree is None or normals is None:
            return self.tree.query(points, eps=eps)
        _, index = self.oriented_tree.query(np.hstack([points, NORMAL_WEIGHT_M * normals]), eps=eps)
        return np.linalg.norm(points - self.points[index], axis=1), index


def icp_batch(observed: np.ndarray, model: Model, X_init: np.ndarray, iterations: int = 100,
              observed_normals: np.ndarray | None = None, eps: float = 0.0,
              plane: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """`icp` from each of the (S, 4, 4) poses in `X_init` at once: (S, 4, 4) poses and (S,) RMS residuals.
    Each pose stops on its own once its residual settles. For ranking only: `eps`, see `Model.match`;
    `plane`, point-to-plane steps (`_plane_step`; needs model normals)."""
    plane = plane and model.normals is not None
    X_inv = _invert(X_init)  # world -> model
    rms = np.full(len(X_inv), np.inf)
    active = np.arange(len(X_inv))
    for _ in range(iterations):
        in_model = _apply(X_inv[active], observed)
        normals = None if observed_normals is None else observed_normals @ X_inv[active, :3, :3].transpose(0, 2, 1)
        dist, index = model.match(in_model.reshape(-1, 3), None if normals is None else normals.reshape(-1, 3), eps)
        matched = model.points[index].reshape(in_model.shape)
        step = (_plane_step(in_model, matched, model.normals[index].reshape(in_model.shape)) if plane
                else _kabsch(in_model, matched))
        X_inv[active] = step @ X_inv[active]
        new_rms = np.sqrt(np.mean(dist.reshape(len(active), -1) ** 2, axis=1))
        settled = np.abs(rms[active] - new_rms) < CONVERGED_M
        rms[active] = new_rms
        active = active[~settled]
        if not active.size:
            break
    return _invert(X_inv), rms


def residuals(observed: np.ndarray, model: Model, X: np.ndarray,
              observed_normals: np.ndarray | None = None) -> np.ndarray:
    """(S,): the RMS distance of the observed points to the model at each of the (S, 4, 4) poses."""
    X_inv = _invert(X)
    in_model = _apply(X_inv, observed)
    normals = None if observed_normals is None else observed_normals @ X_inv[:, :3, :3].transpose(0, 2, 1)
    dist, _ = model.match(in_model.reshape(-1, 3), None if normals is None else normals.reshape(-1, 3))
    return np.sqrt(np.mean(dist.reshape(len(X), -1) ** 2, axis=1))


def icp(observed: np.ndarray, model: Model, X_init: np.ndarray, iterations: int = 100,
        observed_normals: np.ndarray | None = None) -> tuple[np.ndarray, float]:
    """Refine X (model frame -> world) so that the observed points lie on the model. Returns X and the
    RMS distance of the observed points to the model. With normals on both sides (observed ones face the
    camera; a visible surface's outward normal does too), a point matches model points that face the same
    way: the outside of a shell does not slide onto its inside. No trimming: the farthest points are the
    fracture edges, the only thing that pins a shell's turn about its own axis (trimmed at 0.9, an 8 deg
    error grew to 10 deg; untrimmed it fell to 1.4)."""
    X, rms = icp_batch(observed, model, X_init[None], iterations, observed_normals)
    return X[0], float(rms[0])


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
        return float(self.penalties(X[None], model)[0])

    def penalties(self, X: np.ndarray, model: Model, every: int = 1) -> np.ndarray:
        """`penalty` of each of the (S, 4, 4) poses, counted on every `every`-th model point (both terms
        are fractions of points, which a thinned model estimates closely)."""
        points = model.points[::every]
        in_world = _apply(X, points)
        out = np.zeros(len(X))
        if self.floor_z is not None:
            out += 0.05 * np.mean(in_world[..., 2] < self.floor_z - 0.003, axis=1)
        if self.viewpoint is not None and model.normals is not None:
            normals = model.normals[::every] @ X[:, :3, :3].transpose(0, 2, 1)
            facing = np.einsum("sni,sni->sn", normals, self.viewpoint - in_world) > 0
            unexplained = np.zeros_like(facing)
            dist, _ = self.observed_tree.query(in_world[facing], distance_upper_bound=self.unexplained_m)
            unexplained[facing] = dist > self.unexplained_m
            seen = facing.sum(axis=1)
            out += 0.01 * np.where(seen > 0, unexplained.sum(axis=1) / np.maximum(seen, 1), 0.0)
        return out


def half_turns(model: Model) -> np.ndarray:
    """(3, 4, 4): the model turned 180 deg about each of its principal axes (through its centroid); a
    pose X turned is X @ turn. These are the poses a partial view of a near-symmetric piece confuses with
    X (a shell seen from above fits turned end for end or inside out almost as well), so the search tries
    them explicitly."""
    rotation = Rotation.from_rotvec(np.pi * model.principal_axes).as_matrix()
    return _rigid(rotation, model.centre - rotation @ model.centre)


def _with_half_turns(X: np.ndarray, model: Model) -> np.ndarray:
    """(4S, 4, 4): each of the (S, 4, 4) poses, then its three `half_turns`."""
    turns = np.concatenate([np.eye(4)[None], half_turns(model)])
    return (X[:, None] @ turns[None]).reshape(-1, 4, 4)


def _thinned(points: np.ndarray, normals: np.ndarray | None, count: int) -> tuple[np.ndarray, np.ndarray | None]:
    """About `count` of the points (every k-th: deterministic, spread like the cloud)."""
    step = max(1, len(points) // count)
    return points[::step], None if normals is None else normals[::step]


def _centred_starts(observed: np.ndarray, model: Model, count: int, seed: int) -> np.ndarray:
    """(count, 4, 4): seeded random rotations of the model, its centroid on the observed one."""
    rotation = Rotation.random(count, random_state=seed).as_matrix()
    return _rigid(rotation, observed.mean(axis=0) - rotation @ model.centre)


def _best(X: np.ndarray, score: np.ndarray, count: int) -> np.ndarray:
    """The `count` poses of lowest score (ties in input order: deterministic)."""
    return X[np.argsort(score, kind="stable")[:count]]


def _best_distinct(X: np.ndarray, score: np.ndarray, count: int, apart_m: float = 0.005,
                   apart_deg: float = 10.0) -> np.ndarray:
    """Up to `count` poses of lowest score, none within `apart_m` and `apart_deg` of a better one: starts
    that ICP took to the same pose are one candidate, not several."""
    cos_apart = np.cos(np.radians(apart_deg))
    kept: list[int] = []
    for i in np.argsort(score, kind="stable"):
        if kept:
            moved_m = np.linalg.norm(X[kept, :3, 3] - X[i, :3, 3], axis=1)
            cos_turn = (np.einsum("kij,ij->k", X[kept, :3, :3], X[i, :3, :3]) - 1.0) / 2.0
            if np.any((moved_m < apart_m) & (cos_turn > cos_apart)):
                continue
        kept.append(i)
        if len(kept) == count:
            break
    return X[kept]


@dataclass(frozen=True)
class Pass:
    """One batched ICP pass of the search from scratch: on about `points` observed points, against every
    `model_every`-th model point, for up to `iterations`, with `eps`-approximate matches, point-to-plane
    if `plane`."""
    points: int
    model_every: int
    iterations: int
    eps: float = 0.0
    plane: bool = False


# The search from scratch, cheapest first: every start is screened on few points, and only the survivors
# of each pass go on to the next, finer one (the finalists' on half the observed cloud and the whole model;
# the winner is chosen, and refined, on the whole cloud). All but the screen of the random starts (far
# from any fit, where point-to-point is the safer step) step point-to-plane.
SCREEN = Pass(points=24, model_every=4, iterations=3, eps=1.0)
SURVIVING_STARTS = 32
COARSE = Pass(points=32, model_every=2, iterations=4, plane=True)
HALF_TURN_SCREEN = Pass(points=48, model_every=2, iterations=3, eps=1.0, plane=True)
REFINE = Pass(points=64, model_every=1, iterations=5, plane=True)
PENALTY_EVERY = 8  # while ranking, the plausibility penalty is counted on every 8th model point
FINALISTS = 6  # refined candidates chosen, refined again and scored on FINAL's points
FINAL = Pass(points=256, model_every=1, iterations=3, plane=True)
WINNER_TURNED = Pass(points=128, model_every=1, iterations=3, plane=True)


def register(observed: np.ndarray, model: Model, X_guess: np.ndarray | None = None, starts: int = 24,
             seed: int = 0, observed_normals: np.ndarray | None = None,
             plausibility: Plausibility | None = None, keep: int = 12) -> tuple[np.ndarray, float]:
    """The model's pose in the world and its residual. With a guess: ICP from it. Without: a short ICP
    from each of `starts` rotations (centroids matched); the `keep` best distinct scores (residual plus
    the `plausibility` penalty) are refined again, each also half-turned about the model's principal axes
    (`half_turns`), and the best score wins. On the 40 pieces of 20 novel-instance scenes the half
    turns cut the pieces registered more than 15 deg off from 10 to 5. Hopeless starts and half turns
    are dropped early (see the passes above); only the `FINALISTS` best candidates are refined and scored
    on half the cloud, and the winner on the whole of it. With point-to-plane ranking passes of 3-5
    iterations (same 40 pieces, against point-to-point ones of 8-30): 39 instead of 35 within 15 deg,
    median 1.76 mm / 0.94 deg instead of 2.03 mm / 2.4 deg, in under half the CPU time."""
    if X_guess is not None:
        return icp(observed, model, X_guess, observed_normals=observed_normals)

    def run(stage: Pass, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        points, normals = _thinned(observed, observed_normals, stage.points)
        return icp_batch(points, model.thinned(stage.model_every), X, stage.iterations, normals, stage.eps, stage.plane)

    def score(X: np.ndarray, rms: np.ndarray, every: int = PENALTY_EVERY) -> np.ndarray:
        return rms + (plausibility.penalties(X, model, every) if plausibility is not None else 0.0)

    X, rms = run(SCREEN, _centred_starts(observed, model, starts, seed))
    X, rms = run(COARSE, _best(X, rms, max(keep, SURVIVING_STARTS)))
    X, rms = run(HALF_TURN_SCREEN, _with_half_turns(_best_distinct(X, score(X, rms), keep), model))
    X, _ = run(REFINE, _best(X, score(X, rms), keep))
    final_points, final_normals = _thinned(observed, observed_normals, FINAL.points)
    rms = residuals(final_points, model, X, final_normals)
    X, rms = run(FINAL, _best(X, score(X, rms, every=1), FINALISTS))
    best = X[np.argmin(score(X, rms, every=1))]
    # the winner's own half turns, on more points than the screens: a flip they dropped gets a second look
    turned, _ = run(WINNER_TURNED, best @ half_turns(model))
    X = np.concatenate([best[None], turned])
    best = X[np.argmin(score(X, residuals(observed, model, X, observed_normals), every=1))]
    return icp(observed, model, best, observed_normals=observed_normals)


NEAR_SCREEN_ITERATIONS = 5  # register_near: ICP iterations every start gets before all but the best few stop
NEAR_SURVIVORS = 4


def _turns_about(centre: np.ndarray, turns_deg: tuple[float, ...]) -> np.ndarray:
    """(6 len(turns_deg), 4, 4): turns by +-each angle about each world axis through `centre`."""
    rotvecs = [sign * np.radians(angle) * axis for axis in np.eye(3) for angle in turns_deg for sign in (1.0, -1.0)]
    rotation = Rotation.from_rotvec(rotvecs).as_matrix()
    return _rigid(rotation, centre - rotation @ centre)


def register_near(observed: np.ndarray, model: Model, X_guess: np.ndarray, observed_normals: np.ndarray | None = None,
                  turns_deg: tuple[float, ...] = (30.0, 60.0, 90.0)) -> tuple[np.ndarray, float]:
    """ICP from the guess and from the guess turned by +-`turns_deg` about each world axis through the
    observed centroid; the lowest residual wins. For a piece that slipped in the hand: the carried guess
    is off by tens of degrees, beyond what ICP from it alone recovers. All starts get
    `NEAR_SCREEN_ITERATIONS`; only the `NEAR_SURVIVORS` lowest residuals go on to 30."""
    starts = np.concatenate([X_guess[None], _turns_about(observed.mean(axis=0), turns_deg) @ X_guess])
    X, rms = icp_batch(observed, model, starts, NEAR_SCREEN_ITERATIONS, observed_normals)
    X, rms = icp_batch(observed, model, _best(X, rms, NEAR_SURVIVORS), 30 - NEAR_SCREEN_ITERATIONS, observed_normals)
    return icp(observed, model, X[np.argmin(rms)], observed_normals=observed_normals)
