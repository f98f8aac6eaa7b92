"""SYNTHETIC data for tests and smoke runs, not for real training: a box cut by a plane into two
pieces, whose feasible disassembly directions are known analytically (part 2 lies on the +n side of
the cut and may leave along d iff d . n > 0), and synthetic BiAffordance episode records with a
made-up outcome rule (grasps near the cut fail)."""
from __future__ import annotations

import numpy as np

from models.data.episodes import EpisodeRecord
from models.data.pairs import PairSet


def _fibonacci_sphere(n: int) -> np.ndarray:
    i = np.arange(n) + 0.5
    phi = np.arccos(1 - 2 * i / n)
    theta = np.pi * (1 + 5 ** 0.5) * i
    return np.stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)], -1)


def _cut_box_points(rng: np.random.Generator, half: np.ndarray, normal: np.ndarray, n: int
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Surface samples (points, outward normals, side: True on the +normal side) of a box cut through
    its centre by the plane with `normal`: the box faces plus the cut face for each side."""
    areas = 2 * np.array([half[1] * half[2], half[0] * half[2], half[0] * half[1]]) * 4
    m = 4 * n
    axis = rng.choice(3, size=m, p=np.repeat(areas, 1) / areas.sum())
    sign = rng.choice([-1.0, 1.0], size=m)
    p = rng.uniform(-1, 1, size=(m, 3)) * half
    p[np.arange(m), axis] = sign * half[axis]
    nrm = np.zeros((m, 3))
    nrm[np.arange(m), axis] = sign
    # the cut face: sample the plane inside the box
    u = np.cross(normal, [1.0, 0, 0] if abs(normal[0]) < 0.9 else [0, 1.0, 0])
    u /= np.linalg.norm(u)
    v = np.cross(normal, u)
    span = np.linalg.norm(half)
    q = rng.uniform(-span, span, size=(2 * n, 2))
    plane = q[:, :1] * u + q[:, 1:] * v
    plane = plane[np.all(np.abs(plane) <= half, axis=1)]
    return p, nrm, plane


def synthetic_cut_box_pairs(n_pairs: int, seed: int = 0, points_per_piece: int = 1024, n_dirs: int = 500) -> PairSet:
    rng = np.random.default_rng(seed)
    dirs = _fibonacci_sphere(n_dirs).astype(np.float32)
    pts, nrms, feas, names = [], [], [], []
    for i in range(n_pairs):
        half = rng.uniform(0.03, 0.08, size=3)
        normal = rng.normal(size=3)
        normal /= np.linalg.norm(normal)
        p, nrm, plane = _cut_box_points(rng, half, normal, points_per_piece)
        side = p @ normal > 0
        pieces = []
        for j, mask in ((0, ~side), (1, side)):
            cut_normal = normal if j == 0 else -normal  # the cut face's outward normal on this piece
            allp = np.concatenate([p[mask], plane])
            alln = np.concatenate([nrm[mask], np.repeat(cut_normal[None], len(plane), 0)])
            sel = rng.choice(len(allp), points_per_piece, replace=len(allp) < points_per_piece)
            pieces.append((allp[sel], alln[sel]))
        pts.append(np.stack([pc for pc, _ in pieces]))
        nrms.append(np.stack([nc for _, nc in pieces]))
        feas.append(dirs @ normal > 0.0)
        names.append(f"synthetic_cut_box/{seed}/{i}")
    return PairSet(np.stack(pts).astype(np.float32), np.stack(nrms).astype(np.float32),
                   np.repeat(dirs[None], n_pairs, 0), np.stack(feas), tuple(names))


def synthetic_episode(rng: np.random.Generator, pairs: PairSet, index: int) -> EpisodeRecord:
    """One made-up episode on a synthetic cut-box pair (`synthetic_cut_box_pairs`: box centred at the
    origin, cut through it) placed apart on the table: random contact points, orientations near the
    inward normal; success iff both contacts lie farther than 1 cm from the cut plane and both
    approach within 45 deg of the inward normal; a failure is charged to the first gripper that
    breaks the rule."""
    n_obs = 512
    seam_normal = pairs.directions[index][pairs.feasible[index]].mean(0)
    seam_normal /= np.linalg.norm(seam_normal)
    offset = (np.array([0.5, -0.18, 0.05]), np.array([0.5, 0.18, 0.05]))
    clouds, normals, imag, actions, ok = [], [], [], [], []
    for j in (0, 1):
        p = pairs.points[index, j].astype(np.float64)
        n = pairs.normals[index, j].astype(np.float64)
        sel = rng.choice(len(p), n_obs, replace=False)
        imag.append(p.astype(np.float32))
        clouds.append((p[sel] - p.mean(0) + offset[j]).astype(np.float32))
        normals.append(n[sel].astype(np.float32))
        k = int(rng.integers(n_obs))
        inward = -n[sel][k]
        approach = inward + rng.normal(scale=0.35, size=3)
        approach /= np.linalg.norm(approach)
        x = np.cross(approach, rng.normal(size=3))
        x /= np.linalg.norm(x)
        actions.append((clouds[j][k], np.concatenate([approach, x]).astype(np.float32)))
        ok.append(abs(p[sel][k] @ seam_normal) > 0.01 and approach @ inward > np.cos(np.deg2rad(45)))
    phase = None if all(ok) else ("first_grasp" if not ok[0] else "second_grasp")
    alignment = np.eye(4, dtype=np.float32)
    alignment[:3, 3] = (0.5, 0.0, 0.3)
    return EpisodeRecord(
        parts=("piece_0", "piece_1"), observed_points=(clouds[0], clouds[1]),
        observed_normals=(normals[0], normals[1]), imaginary=(imag[0], imag[1]),
        contact_points=(actions[0][0], actions[1][0]), orientations=(actions[0][1], actions[1][1]),
        disassembly_dir=seam_normal.astype(np.float32), alignment=alignment,
        success=all(ok), failure_phase=phase, meta={"source": "synthetic_episode", "pair": pairs.names[index]})
