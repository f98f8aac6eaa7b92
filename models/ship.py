"""The checkpoint that ships with the repository (`models/weights/`): what `policy: learned` and
`runtime serve affordance` load when no `checkpoints` folder is given.

`ship_checkpoints(src, dest)` copies a training folder's two checkpoints, keeping the weights only
(no optimizer or scheduler state: a third of the size, and nothing to resume from by mistake), with
each manifest extended by `weights_sha256` (the shipped .pt's SHA-256, checked on every load), the
source folder and the loss-curve PNG beside it."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import torch

from models.checkpoint import CheckpointError, file_sha256, load_state

SHIPPED = Path(__file__).resolve().parent / "weights"
KINDS = ("shape_model", "affordance")


def ship_checkpoints(src: Path, dest: Path = SHIPPED) -> dict[str, dict]:
    """Both checkpoints of `src` into `dest`, weights only; returns the new manifests by kind."""
    src, dest = Path(src), Path(dest)
    missing = [f"{src / kind}.json" for kind in KINDS if not (src / f"{kind}.json").exists()]
    if missing:
        raise CheckpointError(f"ship: no checkpoint manifest at {', '.join(missing)} (train both first)")
    dest.mkdir(parents=True, exist_ok=True)
    out = {}
    for kind in KINDS:
        state = load_state(src, kind)
        weights = {k: v.detach().cpu().contiguous() for k, v in state["model"].items()}
        torch.save({"model": weights, "step": state.get("step")}, dest / f"{kind}.pt")
        manifest = json.loads((src / f"{kind}.json").read_text())
        manifest.update(weights_sha256=file_sha256(dest / f"{kind}.pt"), shipped_from=str(src), weights_only=True)
        (dest / f"{kind}.json").write_text(json.dumps(manifest, indent=2) + "\n")
        if (src / f"{kind}_losses.png").exists():
            shutil.copy(src / f"{kind}_losses.png", dest / f"{kind}_losses.png")
        out[kind] = manifest
    return out
