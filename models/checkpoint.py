"""Checkpoints: `<dir>/<kind>.pt` (weights, optimizer, scheduler, step) beside `<dir>/<kind>.json`,
the manifest: format and version, architecture, model and training config, data hash, metrics,
code version. Loading checks all of it against what the caller expects and says which differs."""
from __future__ import annotations

import hashlib
import json
import os
import subprocess
from pathlib import Path
from typing import Any

import torch

CHECKPOINT_FORMAT = "biassemble.checkpoint"
CHECKPOINT_VERSION = 1


class CheckpointError(ValueError):
    pass


def code_version() -> str:
    root = Path(__file__).resolve().parent.parent
    try:
        out = subprocess.run(["git", "describe", "--always", "--dirty"], cwd=root, capture_output=True,
                             text=True, timeout=5)
        if out.returncode == 0:
            return out.stdout.strip()
    except (OSError, subprocess.TimeoutExpired):
        pass
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("biassemble-runtime")
    except PackageNotFoundError:
        return "unknown"


def _atomic_write(path: Path, write) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    write(tmp)
    os.replace(tmp, path)


def save_checkpoint(directory: Path, kind: str, state: dict[str, Any], manifest: dict[str, Any]) -> None:
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    full = {"format": CHECKPOINT_FORMAT, "format_version": CHECKPOINT_VERSION, "kind": kind,
            "code_version": code_version(), **manifest}
    _atomic_write(directory / f"{kind}.pt", lambda p: torch.save(state, p))
    _atomic_write(directory / f"{kind}.json", lambda p: p.write_text(json.dumps(full, indent=2)))


def read_manifest(directory: Path, kind: str, architecture: str) -> dict:
    path = Path(directory) / f"{kind}.json"
    if not path.exists():
        raise CheckpointError(f"{path}: no checkpoint manifest (expected a '{kind}' checkpoint in {directory})")
    manifest = json.loads(path.read_text())
    if manifest.get("format") != CHECKPOINT_FORMAT:
        raise CheckpointError(f"{path}: format {manifest.get('format')!r}, expected {CHECKPOINT_FORMAT!r}")
    if manifest.get("format_version") != CHECKPOINT_VERSION:
        raise CheckpointError(f"{path}: format_version {manifest.get('format_version')!r}, "
                              f"expected {CHECKPOINT_VERSION}")
    if manifest.get("architecture") != architecture:
        raise CheckpointError(f"{path}: architecture {manifest.get('architecture')!r}, expected {architecture!r}")
    return manifest


def file_sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def load_state(directory: Path, kind: str) -> dict:
    """The .pt's contents; where the manifest records the file's SHA-256 (a shipped checkpoint,
    models/ship.py), the file must have it."""
    path = Path(directory) / f"{kind}.pt"
    if not path.exists():
        raise CheckpointError(f"{path}: weights missing beside the manifest")
    manifest_path = path.with_suffix(".json")
    expected = json.loads(manifest_path.read_text()).get("weights_sha256") if manifest_path.exists() else None
    if expected is not None:
        found = file_sha256(path)
        if found != expected:
            raise CheckpointError(f"{path}: SHA-256 {found[:12]}.. does not match {manifest_path}:weights_sha256 "
                                  f"{expected[:12]}.. (the weights and their manifest are from different runs)")
    return torch.load(path, map_location="cpu", weights_only=False)


def load_weights(model: torch.nn.Module, weights: dict[str, torch.Tensor], where: str) -> None:
    """Strict load, with an error naming the first parameter that differs."""
    own = model.state_dict()
    missing = sorted(set(own) - set(weights))
    extra = sorted(set(weights) - set(own))
    if missing or extra:
        raise CheckpointError(f"{where}: architecture mismatch: missing {missing[:3]}, unexpected {extra[:3]}")
    for name, t in own.items():
        if t.shape != weights[name].shape:
            raise CheckpointError(f"{where}: architecture mismatch at {name}: checkpoint has "
                                  f"{tuple(weights[name].shape)}, the model expects {tuple(t.shape)}")
    model.load_state_dict(weights)  # copies into the model's own device
