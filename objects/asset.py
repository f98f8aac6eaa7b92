"""What a built asset is: pieces ready for simulation, stored in the cache.

Frame convention: every piece's body frame IS the frame of the unbroken object (origin at the whole
object's volume centroid, z up along its axis); all piece vertices, COMs and collision parts are in
that frame. Two pieces whose body frames coincide are assembled.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import trimesh


@dataclass(frozen=True, eq=False)
class PieceAsset:
    name: str  # "piece_0", ...
    visual_obj: Path  # OBJ with vertex normals (Drake's VTK renderer needs them)
    collision_objs: tuple[Path, ...]  # one convex part per OBJ
    mass: float  # kg
    com: np.ndarray  # (3,) in the body (= object) frame
    inertia: np.ndarray  # (3, 3) about the COM, body-frame axes, kg m^2
    seam_face_mask: np.ndarray  # (faces,) bool, per face of `mesh()` (and of the visual OBJ)
    volume: float  # m^3
    mesh_file: Path  # .npz with the exact vertices/faces/seam mask of the visual mesh

    def mesh(self) -> trimesh.Trimesh:
        """The piece's watertight surface, face order matching `seam_face_mask`."""
        with np.load(self.mesh_file) as data:
            return trimesh.Trimesh(data["vertices"], data["faces"], process=False)

    def sample_surface(self, count: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """`count` area-uniform surface points of the piece (body frame), their face normals, and
        whether each lies on a seam face: the per-part clouds and seam labels a model trains on."""
        mesh = self.mesh()
        points, faces = trimesh.sample.sample_surface(mesh, count, seed=seed)
        return points, mesh.face_normals[faces], self.seam_face_mask[faces]

    def collision_meshes(self) -> list[trimesh.Trimesh]:
        return [trimesh.load(p, file_type="obj", process=False, force="mesh") for p in self.collision_objs]

    @property
    def seam_faces(self) -> np.ndarray:
        return np.flatnonzero(self.seam_face_mask)


@dataclass(frozen=True, eq=False)
class AssetRecord:
    id: str  # e.g. "Mug-0003-s0-p2"
    category: str
    instance: int
    seed: int
    split: str  # train | novel_instances | novel_categories | external
    pieces: tuple[PieceAsset, ...]
    cache_key: str
    directory: Path = Path()
    kind: str = "fractured"  # "fractured" or "bottle_cap" (piece_0 the bottle, piece_1 its cap)
    neighbours: tuple[tuple[int, int], ...] = field(default_factory=tuple)  # pieces that share a seam
    source: str = ""  # "procedural", a mesh file, or piece files

    def assembled_poses(self) -> list[np.ndarray]:
        """Body poses of the pieces in the unbroken object's frame: all identity, by the convention."""
        return [np.eye(4) for _ in self.pieces]

    def piece(self, name: str) -> PieceAsset:
        for p in self.pieces:
            if p.name == name:
                return p
        raise KeyError(f"asset {self.id} has no piece {name!r}; it has {', '.join(p.name for p in self.pieces)}")

    @property
    def total_mass(self) -> float:
        return float(sum(p.mass for p in self.pieces))
