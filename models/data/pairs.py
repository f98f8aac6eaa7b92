"""Training pairs for the disassembly and transformation predictors, from geometry alone.

A `PairSet` holds, per fractured pair: surface points + normals of both pieces in the unbroken
object's frame (z up), and candidate directions with a feasibility label each (part 2 can slide away
from part 1 along it without collision). `make_shape_batch` turns pairs into training batches:

- the imaginary shape S: both pieces under one random rotation Q (S's frame is arbitrary);
- the label direction: a feasible direction drawn at random, in S's frame (cVAE over the feasible set);
- the scene: each piece dropped on the table in a random yaw and small tilt, one on each side of the
  line between the robots (sides drawn at random), seen by a camera as the points facing it;
- the alignment target (this project's geometric definition, documented in models/README.md): the
  object rotated from its upright frame by the smallest rotation that takes the drawn disassembly
  direction onto the line between the robots (pointing at the side part 2 lies on), its centroid at
  the midpoint of the two pieces' resting centroids raised by `lift`. In S's frame: R = R_up Q^T.

On disk a PairSet is one .npz plus a JSON manifest; `build_pairs_from_objects` writes it from the
objects package (cached by content hash)."""
from __future__ import annotations

import hashlib
import json
import os
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from models.geometry import minimal_rotation, random_rotations
from models.predictors.shape_model import ShapeBatch

PAIRS_FORMAT = "biassemble.pairs"
PAIRS_VERSION = 1


@dataclass(frozen=True)
class PairSet:
    points: np.ndarray  # (M, 2, P, 3) float32, object frame
    normals: np.ndarray  # (M, 2, P, 3)
    directions: np.ndarray  # (M, K, 3) unit
    feasible: np.ndarray  # (M, K) bool
    names: tuple[str, ...]

    def __post_init__(self) -> None:
        M = self.points.shape[0]
        for name, arr, shape in [("points", self.points, (M, 2, None, 3)), ("normals", self.normals, (M, 2, None, 3)),
                                 ("directions", self.directions, (M, None, 3)), ("feasible", self.feasible, (M, None))]:
            if arr.ndim != len(shape) or any(s is not None and a != s for a, s in zip(arr.shape, shape)):
                raise ValueError(f"PairSet.{name}: shape {arr.shape}, expected {shape}")
        if len(self.names) != M:
            raise ValueError(f"PairSet.names: {len(self.names)} names for {M} pairs")
        empty = [n for n, f in zip(self.names, self.feasible) if not f.any()]
        if empty:
            raise ValueError(f"PairSet: pairs with no feasible direction: {empty}")

    def __len__(self) -> int:
        return self.points.shape[0]

    def subset(self, idx: list[int] | np.ndarray) -> "PairSet":
        idx = np.asarray(idx)
        return PairSet(self.points[idx], self.normals[idx], self.directions[idx], self.feasible[idx],
                       tuple(self.names[i] for i in idx))

    def digest(self) -> str:
        h = hashlib.sha256()
        for arr in (self.points, self.directions, self.feasible):
            h.update(np.ascontiguousarray(arr).tobytes())
        h.update("|".join(self.names).encode())
        return h.hexdigest()[:16]

    def save(self, path: Path) -> None:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp.npz")
        np.savez_compressed(tmp, points=self.points, normals=self.normals, directions=self.directions,
                            feasible=self.feasible, names=np.array(self.names),
                            format=np.array(PAIRS_FORMAT), version=np.array(PAIRS_VERSION))
        os.replace(tmp, path)

    @staticmethod
    def load(path: Path) -> "PairSet":
        path = Path(path)
        with np.load(path) as z:
            fmt, ver = str(z["format"]) if "format" in z else None, int(z["version"]) if "version" in z else None
            if fmt != PAIRS_FORMAT or ver != PAIRS_VERSION:
                raise ValueError(f"{path}: format {fmt!r} version {ver}, expected {PAIRS_FORMAT!r} version {PAIRS_VERSION}")
            return PairSet(z["points"], z["normals"], z["directions"], z["feasible"].astype(bool),
                           tuple(str(n) for n in z["names"]))


def sample_surface(mesh, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    import trimesh

    pts, face = trimesh.sample.sample_surface(mesh, n, seed=seed)
    return pts.astype(np.float32), mesh.face_normals[face].astype(np.float32)


def build_pairs_from_objects(specs: list, points_per_piece: int = 2048, n_dirs: int = 500,
                             cache_dir: Path = Path(".cache/models/pairs")) -> PairSet:
    """Pieces 0 and 1 of each `objects.ObjectSpec`, piece 1 moving; cached by content hash."""
    from objects import load_asset
    from objects.disassembly import feasible_directions

    key = hashlib.sha256(json.dumps({"specs": [repr(s) for s in specs], "points": points_per_piece,
                                     "dirs": n_dirs, "v": PAIRS_VERSION}).encode()).hexdigest()[:16]
    path = Path(cache_dir) / f"pairs_{key}.npz"
    if path.exists():
        return PairSet.load(path)
    pts, nrm, dirs, feas, names = [], [], [], [], []
    for i, spec in enumerate(specs):
        asset = load_asset(spec)
        p_n = [sample_surface(asset.pieces[j].mesh(), points_per_piece, seed=1000 * i + j) for j in (0, 1)]
        gt = feasible_directions(asset, moving=1, n_dirs=n_dirs)
        if not np.any(gt.feasible):
            continue
        pts.append(np.stack([p for p, _ in p_n]))
        nrm.append(np.stack([n for _, n in p_n]))
        dirs.append(np.asarray(gt.directions, np.float32))
        feas.append(np.asarray(gt.feasible, bool))
        names.append(f"{spec.category}/{spec.instance}/{spec.seed}")
    pairs = PairSet(np.stack(pts), np.stack(nrm), np.stack(dirs), np.stack(feas), tuple(names))
    pairs.save(path)
    return pairs


@dataclass(frozen=True)
class SceneSettings:
    points_per_part: int = 512  # imaginary shape points per part
    scene_points: int = 2048  # observed cloud, both parts
    side_offset: float = 0.18  # m, each part's distance from the centre line along y
    position_noise: float = 0.03
    max_tilt_deg: float = 10.0
    lift: float = 0.25  # m, the alignment centroid above the parts' resting midpoint
    camera: tuple[float, float, float] = (0.6, 0.0, 0.7)

    def as_dict(self) -> dict:
        return asdict(self)


def _rot_z(theta: torch.Tensor) -> torch.Tensor:
    c, s = torch.cos(theta), torch.sin(theta)
    z, o = torch.zeros_like(c), torch.ones_like(c)
    return torch.stack([c, -s, z, s, c, z, z, z, o], -1).reshape(-1, 3, 3)


def _tilt(n: int, max_deg: float, g: torch.Generator) -> torch.Tensor:
    axis = F.normalize(torch.cat([torch.randn(n, 2, generator=g), torch.zeros(n, 1)], -1), dim=-1)
    angle = torch.rand(n, generator=g) * np.deg2rad(max_deg)
    K = torch.zeros(n, 3, 3)
    K[:, 0, 2], K[:, 1, 2], K[:, 2, 0], K[:, 2, 1] = axis[:, 1], -axis[:, 0], -axis[:, 1], axis[:, 0]
    s, c = torch.sin(angle)[:, None, None], torch.cos(angle)[:, None, None]
    return torch.eye(3) + s * K + (1 - c) * (K @ K)


def _visible_sample(points: torch.Tensor, normals: torch.Tensor, camera: torch.Tensor, n: int,
                    g: torch.Generator) -> torch.Tensor:
    """(P, 3) -> (n, 3): points whose normal faces the camera, drawn with replacement."""
    facing = ((camera - points) * normals).sum(-1) > 0
    pool = torch.nonzero(facing).squeeze(-1)
    if pool.numel() == 0:
        pool = torch.arange(points.shape[0])
    return points[pool[torch.randint(pool.numel(), (n,), generator=g)]]


def make_shape_batch(pairs: PairSet, index: np.ndarray, settings: SceneSettings, g: torch.Generator) -> ShapeBatch:
    B = len(index)
    pts = torch.from_numpy(pairs.points[index])  # (B, 2, P, 3)
    nrm = torch.from_numpy(pairs.normals[index])
    P = pts.shape[2]
    n = settings.points_per_part
    Q = random_rotations(B, g)
    sub = torch.stack([torch.randperm(P, generator=g)[:n] for _ in range(2 * B)]).reshape(B, 2, n)
    part = torch.gather(pts, 2, sub.unsqueeze(-1).expand(-1, -1, -1, 3)) @ Q.unsqueeze(1).transpose(-1, -2)
    # a feasible direction per pair, in the object frame
    feas = torch.from_numpy(pairs.feasible[index]).float()
    pick = torch.multinomial(feas, 1, generator=g).squeeze(-1)
    d_obj = torch.from_numpy(pairs.directions[index])[torch.arange(B), pick]
    # resting poses: part 1 on side s, part 2 on side -s
    side = torch.where(torch.rand(B, generator=g) < 0.5, -1.0, 1.0)
    camera = torch.tensor(settings.camera)
    scene, flags, centroids = [], [], []
    for b in range(B):
        clouds = []
        cents = []
        for j, y in ((0, side[b] * settings.side_offset), (1, -side[b] * settings.side_offset)):
            Rj = _rot_z(torch.rand(1, generator=g) * 2 * np.pi)[0] @ _tilt(1, settings.max_tilt_deg, g)[0]
            p = pts[b, j] @ Rj.T
            c_obj = pts[b, j].mean(0)
            off = torch.tensor([0.0, float(y), 0.0]) + torch.randn(3, generator=g) * settings.position_noise
            shift = off - (c_obj @ Rj.T)
            p = p + shift
            shift_z = -p[:, 2].min()
            p[:, 2] += shift_z
            cents.append(c_obj @ Rj.T + shift + torch.tensor([0.0, 0.0, float(shift_z)]))
            clouds.append(_visible_sample(p, nrm[b, j] @ Rj.T, camera, settings.scene_points // 2, g))
        scene.append(torch.cat(clouds))
        f = torch.zeros(settings.scene_points // 2 * 2, 2)
        f[: settings.scene_points // 2, 0] = 1.0
        f[settings.scene_points // 2:, 1] = 1.0
        flags.append(f)
        centroids.append(torch.stack(cents))
    scene_t = torch.stack(scene)
    cents_t = torch.stack(centroids)  # (B, 2, 3)
    axis = F.normalize(cents_t[:, 1] - cents_t[:, 0], dim=-1)
    a_w = torch.zeros(B, 3)
    a_w[:, 1] = torch.sign(axis[:, 1])
    R_up = minimal_rotation(d_obj, a_w)  # object frame -> world
    t_gt = cents_t.mean(1) + torch.tensor([0.0, 0.0, settings.lift])
    return ShapeBatch(part[:, 0].contiguous(), part[:, 1].contiguous(), (Q @ d_obj.unsqueeze(-1)).squeeze(-1),
                      scene_t, torch.stack(flags), R_up @ Q.transpose(1, 2), t_gt, Q)


def direction_feasible(pairs: PairSet, index: int, direction_obj: np.ndarray) -> bool:
    """Is a direction (object frame) feasible? The label of the nearest candidate direction."""
    d = np.asarray(direction_obj, np.float64)
    d = d / np.linalg.norm(d)
    return bool(pairs.feasible[index][int(np.argmax(pairs.directions[index] @ d))])
