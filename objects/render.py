"""PNG pictures of assets (matplotlib, headless): pieces in distinct colours, slightly pulled apart
so the seams (drawn darker) show, with optional disassembly directions."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402

from objects.asset import AssetRecord  # noqa: E402

PIECE_RGB = np.array([
    (0.90, 0.45, 0.20), (0.20, 0.55, 0.90), (0.35, 0.75, 0.35), (0.85, 0.75, 0.25),
    (0.65, 0.40, 0.80), (0.90, 0.35, 0.55), (0.30, 0.75, 0.75), (0.55, 0.55, 0.55),
])
_LIGHT = np.array([0.4, -0.5, 0.75]) / np.linalg.norm([0.4, -0.5, 0.75])


def draw_asset(ax, asset: AssetRecord, *, explode: float = 0.012, directions: np.ndarray | None = None,
               moving: int = 1) -> None:
    """Draw the pieces on a 3D axis, each moved `explode` metres away from the object's centroid."""
    lows, highs = [], []
    for k, piece in enumerate(asset.pieces):
        mesh = piece.mesh()
        away = piece.com / (np.linalg.norm(piece.com) + 1e-12) * explode
        triangles = mesh.triangles + away
        shade = 0.35 + 0.65 * np.clip(mesh.face_normals @ _LIGHT, 0.0, 1.0)
        base = np.where(piece.seam_face_mask[:, None], PIECE_RGB[k % 8] * 0.45, PIECE_RGB[k % 8])
        ax.add_collection3d(Poly3DCollection(triangles, facecolors=np.clip(base * shade[:, None], 0, 1), linewidths=0))
        lows.append(triangles.reshape(-1, 3).min(0))
        highs.append(triangles.reshape(-1, 3).max(0))
    lo, hi = np.min(lows, 0), np.max(highs, 0)
    if directions is not None and len(directions):
        origin = asset.pieces[moving].com
        length = 0.6 * float(np.max(hi - lo))
        ax.quiver(*np.repeat(origin[None], len(directions), 0).T, *(directions * length).T, color="k",
                  linewidth=0.5, arrow_length_ratio=0.1, alpha=0.35)
    centre, half = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo))
    for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre):
        setter(c - half, c + half)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=20, azim=-60)
    ax.set_axis_off()


def picture(asset: AssetRecord, path: Path, directions: np.ndarray | None = None) -> Path:
    figure = plt.figure(figsize=(5, 5), dpi=120)
    ax = figure.add_subplot(projection="3d")
    draw_asset(ax, asset, directions=directions)
    ax.set_title(f"{asset.id} ({asset.split})", fontsize=9)
    figure.savefig(path, bbox_inches="tight")
    plt.close(figure)
    return path


def contact_sheet(assets: list[AssetRecord], path: Path, columns: int = 5) -> Path:
    rows = int(np.ceil(len(assets) / columns))
    figure = plt.figure(figsize=(3.2 * columns, 3.4 * rows), dpi=110)
    for i, asset in enumerate(assets):
        ax = figure.add_subplot(rows, columns, i + 1, projection="3d")
        draw_asset(ax, asset)
        extent = np.ptp(np.vstack([p.mesh().vertices for p in asset.pieces]), axis=0).max() * 100
        ax.set_title(f"{asset.category} ({asset.split.replace('_', ' ')})\n{len(asset.pieces)} pieces, {extent:.0f} cm", fontsize=9)
    figure.tight_layout()
    figure.savefig(path, bbox_inches="tight")
    plt.close(figure)
    return path
