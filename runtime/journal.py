"""Append-only JSON-lines files that a killed process cannot corrupt, and the one-writer lock of a folder
(collections, evaluations): a line is written whole and synced before it counts, a torn last line is cut off
when the file is opened again, and the lock is an flock that the kernel lets go of when its holder dies."""
from __future__ import annotations

import fcntl
import json
import os
from pathlib import Path
from typing import IO


def append_line(path: Path, entry: dict) -> None:
    with open(path, "a") as f:
        f.write(json.dumps(entry) + "\n")
        f.flush()
        os.fsync(f.fileno())


def drop_torn_line(path: Path) -> bool:
    """Cut off a last line a kill left half-written; True if there was one."""
    raw = path.read_bytes() if path.exists() else b""
    if raw and not raw.endswith(b"\n"):
        path.write_bytes(raw[: raw.rfind(b"\n") + 1])
        return True
    return False


def read_lines(path: Path) -> list[dict]:
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


class JournalFolder:
    """A folder that one process writes at a time, with a JSON document (`identity_name`) saying what it holds.
    Use as a context manager around `claim()` and the writes: it holds the writer's lock (an flock on
    `root/.lock`)."""

    def __init__(self, root: Path, identity_name: str):
        self.root = Path(root)
        self.identity_path = self.root / identity_name
        self._lock: IO | None = None

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        if self._lock is not None:
            self._lock.close()
            self._lock = None

    def identity(self) -> dict | None:
        return json.loads(self.identity_path.read_text()) if self.identity_path.exists() else None

    def claim(self, identity: dict, busy: Exception) -> dict | None:
        """Take the writer's lock (raise `busy` if another process holds it) and return the identity the folder
        holds; None where it held none, and now holds `identity` (written whole or not at all)."""
        self.root.mkdir(parents=True, exist_ok=True)
        if self._lock is None:
            lock = open(self.root / ".lock", "w")
            try:
                fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                lock.close()
                raise busy from None
            self._lock = lock
        held = self.identity()
        if held is None:
            tmp = self.identity_path.with_suffix(".json.tmp")
            tmp.write_text(json.dumps(identity, indent=2))
            tmp.replace(self.identity_path)
        return held
