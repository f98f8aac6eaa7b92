"""A Rerun recording (.rrd) of an asset: each piece's mesh, its seam faces, its convex collision
parts, and the feasible disassembly directions of the moving piece."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import rerun as rr

from objects.asset import AssetRecord
from objects.disassembly import DisassemblyGT
from objects.render import PIECE_RGB

APPLICATION_ID = "biassemble_objects"


def write_recording(asset: AssetRecord, path: Path, gt: DisassemblyGT | None = None) -> Path:
    recording = rr.RecordingStream(APPLICATION_ID, recording_id=asset.id)
    recording.save(str(path))
    recording.log("/world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    for k, piece in enumerate(asset.pieces):
        mesh = piece.mesh()
        colour = (PIECE_RGB[k % 8] * 255).astype(np.uint8)
        base = f"/world/objects/{piece.name}"
        recording.log(f"{base}/mesh", rr.Mesh3D(vertex_positions=mesh.vertices, triangle_indices=mesh.faces,
                                                vertex_normals=mesh.vertex_normals, albedo_factor=colour), static=True)
        seam = mesh.faces[piece.seam_face_mask]
        recording.log(f"{base}/seam", rr.Mesh3D(vertex_positions=mesh.vertices + 1e-4 * mesh.vertex_normals,
                                                triangle_indices=seam, albedo_factor=(200, 30, 30)), static=True)
        for j, hull in enumerate(piece.collision_meshes()):
            recording.log(f"{base}/collision/{j}", rr.Mesh3D(vertex_positions=hull.vertices, triangle_indices=hull.faces,
                                                             albedo_factor=(*colour[:3], 90)), static=True)
        recording.log(f"{base}/com", rr.Points3D([piece.com], radii=0.003, colors=[colour]), static=True)
    if gt is not None:
        origin = asset.pieces[gt.moving].com
        free = gt.feasible_directions
        recording.log("/world/disassembly/feasible", rr.Arrows3D(
            origins=np.repeat(origin[None], len(free), 0), vectors=free * 0.06, radii=0.0008, colors=(40, 180, 60)), static=True)
        if len(free):
            recording.log("/world/disassembly/central", rr.Arrows3D(
                origins=[origin], vectors=[gt.central_direction() * 0.1], radii=0.002, colors=(20, 20, 20)), static=True)
        recording.log("/world/disassembly/fraction", rr.TextDocument(
            f"moving {asset.pieces[gt.moving].name}: {gt.fraction:.3f} of {len(gt.directions)} directions feasible"), static=True)
    recording.flush()
    recording.disconnect()
    return path
