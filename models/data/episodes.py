"""The episode-record format for BiAffordance training, version 1.

A record directory holds
    index.jsonl        one JSON line per episode, appended last (a line is the commit point)
    episodes/<id>.npz  the arrays of that episode, written atomically before its index line
Index line: {"format": "biassemble.episodes", "version": 1, "id": "000042", "file":
"episodes/000042.npz", "parts": [name1, name2], "success": bool, "failure_phase": null |
"first_grasp" | "second_grasp" | "assembly", "meta": {...}}.
Arrays in the .npz (world frame unless said; metres):
    observed_points_1/2 (N_i, 3), observed_normals_1/2 (N_i, 3)   the observed partial clouds
    imaginary_1/2 (M_i, 3)    complete parts in their assembled relative pose, any frame ("S")
    contact_1/2 (3,)          gripper i's contact point
    orientation_1/2 (6,)      gripper i's approach axis (3) then x axis (3), unit, orthogonal
    disassembly_dir (3,)      v' at the alignment pose: part 2 slides away from part 1 along it
    alignment (4, 4)          M: S's frame -> the alignment pose
Gripper 1 grasps part 1 (the first name). Appending never rewrites earlier files, so several
collectors may append to different directories and the directories be merged by concatenating
index lines and copying files. A collector that was killed may leave a torn last index line and
files without a line; `repair()` drops both before it appends again."""
from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

import numpy as np

EPISODES_FORMAT = "biassemble.episodes"
EPISODES_VERSION = 1
FAILURE_PHASES = ("first_grasp", "second_grasp", "assembly")


class EpisodeFormatError(ValueError):
    """A record that does not follow the format; the message names the file and the field."""


@dataclass(frozen=True)
class EpisodeRecord:
    parts: tuple[str, str]
    observed_points: tuple[np.ndarray, np.ndarray]
    observed_normals: tuple[np.ndarray, np.ndarray]
    imaginary: tuple[np.ndarray, np.ndarray]
    contact_points: tuple[np.ndarray, np.ndarray]
    orientations: tuple[np.ndarray, np.ndarray]
    disassembly_dir: np.ndarray
    alignment: np.ndarray
    success: bool
    failure_phase: str | None
    meta: dict = field(default_factory=dict)

    def validate(self, where: str = "EpisodeRecord") -> None:
        if self.success and self.failure_phase is not None:
            raise EpisodeFormatError(f"{where}: failure_phase {self.failure_phase!r} on a successful episode")
        if not self.success and self.failure_phase not in FAILURE_PHASES:
            raise EpisodeFormatError(f"{where}: failure_phase {self.failure_phase!r}, expected one of {FAILURE_PHASES}")
        for name, arr, shape in self._arrays():
            if arr.ndim != len(shape) or any(s is not None and a != s for a, s in zip(arr.shape, shape)):
                raise EpisodeFormatError(f"{where}: {name} has shape {arr.shape}, expected {shape}")
            if not np.all(np.isfinite(arr)):
                raise EpisodeFormatError(f"{where}: {name} has non-finite values")

    def _arrays(self) -> list[tuple[str, np.ndarray, tuple]]:
        out = []
        for i in (0, 1):
            out += [(f"observed_points_{i + 1}", self.observed_points[i], (None, 3)),
                    (f"observed_normals_{i + 1}", self.observed_normals[i], (self.observed_points[i].shape[0], 3)),
                    (f"imaginary_{i + 1}", self.imaginary[i], (None, 3)),
                    (f"contact_{i + 1}", self.contact_points[i], (3,)),
                    (f"orientation_{i + 1}", self.orientations[i], (6,))]
        return out + [("disassembly_dir", self.disassembly_dir, (3,)), ("alignment", self.alignment, (4, 4))]


class EpisodeStore:
    def __init__(self, root: Path):
        self.root = Path(root)
        self.index_path = self.root / "index.jsonl"

    def append(self, record: EpisodeRecord) -> str:
        record.validate()
        (self.root / "episodes").mkdir(parents=True, exist_ok=True)
        ep_id = f"{self._next_number():06d}"
        rel = f"episodes/{ep_id}.npz"
        tmp = self.root / "episodes" / f".{ep_id}.{os.getpid()}.tmp.npz"
        np.savez_compressed(tmp, **{name: np.asarray(arr, np.float32) for name, arr, _ in record._arrays()})
        os.replace(tmp, self.root / rel)
        line = {"format": EPISODES_FORMAT, "version": EPISODES_VERSION, "id": ep_id, "file": rel,
                "parts": list(record.parts), "success": bool(record.success),
                "failure_phase": record.failure_phase, "meta": record.meta}
        with open(self.index_path, "a") as f:
            f.write(json.dumps(line) + "\n")
            f.flush()
            os.fsync(f.fileno())
        return ep_id

    def _next_number(self) -> int:
        return len(self._index_lines()) + 1 if self.index_path.exists() else 1

    def entries(self) -> list[dict]:
        """The index lines (checked), in order; empty for a directory not written yet."""
        return self._index_lines() if self.index_path.exists() else []

    def repair(self) -> list[str]:
        """Undo what a writer killed mid-append left: a last index line without its newline (torn) and
        episode files that no index line names (written, never committed). Returns what it removed."""
        removed: list[str] = []
        if self.index_path.exists():
            raw = self.index_path.read_bytes()
            if raw and not raw.endswith(b"\n"):
                keep = raw[: raw.rfind(b"\n") + 1]
                self.index_path.write_bytes(keep)
                removed.append(f"{self.index_path.name}: torn last line ({len(raw) - len(keep)} bytes)")
        named = {e["file"] for e in self.entries()}
        folder = self.root / "episodes"
        for path in sorted(folder.iterdir()) if folder.is_dir() else []:
            if f"episodes/{path.name}" not in named:
                path.unlink()
                removed.append(f"episodes/{path.name}")
        return removed

    def _index_lines(self) -> list[dict]:
        lines = []
        with open(self.index_path) as f:
            for n, raw in enumerate(f, 1):
                if not raw.strip():
                    continue
                try:
                    entry = json.loads(raw)
                except json.JSONDecodeError as e:
                    raise EpisodeFormatError(f"{self.index_path}:{n}: not JSON ({e.msg})") from e
                for key in ("format", "version", "id", "file", "parts", "success", "failure_phase"):
                    if key not in entry:
                        raise EpisodeFormatError(f"{self.index_path}:{n}: missing key {key!r}")
                if entry["format"] != EPISODES_FORMAT or entry["version"] != EPISODES_VERSION:
                    raise EpisodeFormatError(
                        f"{self.index_path}:{n}: format {entry['format']!r} version {entry['version']}, "
                        f"expected {EPISODES_FORMAT!r} version {EPISODES_VERSION}")
                lines.append(entry)
        return lines

    def __len__(self) -> int:
        return len(self._index_lines()) if self.index_path.exists() else 0

    def records(self) -> Iterator[EpisodeRecord]:
        if not self.index_path.exists():
            raise EpisodeFormatError(f"{self.root}: no index.jsonl (not an episode directory)")
        for entry in self._index_lines():
            yield self.load(entry)

    def load(self, entry: dict) -> EpisodeRecord:
        """The record an index line (`entries()`) names."""
        path = self.root / entry["file"]
        if not path.exists():
            raise EpisodeFormatError(f"{self.index_path}: episode {entry['id']}: missing file {path}")
        with np.load(path) as z:
            def get(key: str) -> np.ndarray:
                if key not in z:
                    raise EpisodeFormatError(f"{path}: missing array {key!r}")
                return z[key]
            rec = EpisodeRecord(
                parts=tuple(entry["parts"]),
                observed_points=(get("observed_points_1"), get("observed_points_2")),
                observed_normals=(get("observed_normals_1"), get("observed_normals_2")),
                imaginary=(get("imaginary_1"), get("imaginary_2")),
                contact_points=(get("contact_1"), get("contact_2")),
                orientations=(get("orientation_1"), get("orientation_2")),
                disassembly_dir=get("disassembly_dir"), alignment=get("alignment"),
                success=bool(entry["success"]), failure_phase=entry["failure_phase"], meta=entry.get("meta", {}))
        rec.validate(str(path))
        return rec

    def digest(self) -> str:
        import hashlib

        return hashlib.sha256(self.index_path.read_bytes()).hexdigest()[:16]
