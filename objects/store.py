"""Write a fragment set as a cache entry (visual OBJ, exact mesh, convex parts, mass properties) and
read an entry back as an `AssetRecord`."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

from objects.asset import AssetRecord, PieceAsset
from objects.cache import read_record
from objects.decompose import DecompositionSettings, convex_parts
from objects.fracture import Fragment


def write_obj_with_normals(mesh: trimesh.Trimesh, path: Path) -> None:
    """OBJ with `vn` lines and `f v//vn` faces, face order preserved (Drake's VTK renderer needs normals)."""
    normals = mesh.vertex_normals
    lines = [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in mesh.vertices]
    lines += [f"vn {x:.6f} {y:.6f} {z:.6f}" for x, y, z in normals]
    lines += [f"f {a}//{a} {b}//{b} {c}//{c}" for a, b, c in (mesh.faces + 1)]
    path.write_text("\n".join(lines) + "\n")


def write_pieces(directory: Path, fragments: list[Fragment], density: float,
                 decomposition: DecompositionSettings) -> list[dict]:
    """Write every fragment's files into `directory`; return their JSON descriptions."""
    pieces = []
    for index, fragment in enumerate(fragments):
        name = f"piece_{index}"
        mesh = trimesh.Trimesh(fragment.vertices, fragment.faces, process=False)
        mesh.density = density
        np.savez(directory / f"{name}.npz", vertices=fragment.vertices, faces=fragment.faces, seam=fragment.seam)
        write_obj_with_normals(mesh, directory / f"{name}.obj")
        hulls = (list(fragment.convex_parts) if fragment.convex_parts is not None
                 else convex_parts(fragment.vertices, fragment.faces, decomposition))
        hull_files = []
        for j, hull in enumerate(hulls):
            hull_file = f"{name}_convex_{j}.obj"
            write_obj_with_normals(hull, directory / hull_file)
            hull_files.append(hull_file)
        pieces.append({
            "name": name,
            "visual_obj": f"{name}.obj",
            "mesh_file": f"{name}.npz",
            "collision_objs": hull_files,
            "volume": float(mesh.volume),
            "mass": float(mesh.mass),
            "com": [float(c) for c in mesh.center_mass],
            "inertia": np.asarray(mesh.moment_inertia).tolist(),
            "faces": int(len(fragment.faces)),
            "seam_faces": int(fragment.seam.sum()),
        })
    return pieces


def record_from_entry(entry: Path) -> AssetRecord:
    data = read_record(entry)
    pieces = []
    for p in data["pieces"]:
        with np.load(entry / p["mesh_file"]) as arrays:
            seam = arrays["seam"].astype(bool)
        pieces.append(PieceAsset(
            name=p["name"],
            visual_obj=entry / p["visual_obj"],
            collision_objs=tuple(entry / f for f in p["collision_objs"]),
            mass=p["mass"],
            com=np.asarray(p["com"]),
            inertia=np.asarray(p["inertia"]),
            seam_face_mask=seam,
            volume=p["volume"],
            mesh_file=entry / p["mesh_file"],
        ))
    return AssetRecord(
        id=data["id"], category=data["category"], instance=data["instance"], seed=data["seed"],
        split=data["split"], pieces=tuple(pieces), cache_key=data["cache_key"], directory=entry,
        kind=data["kind"], neighbours=tuple(tuple(n) for n in data["neighbours"]), source=data["source"],
    )
