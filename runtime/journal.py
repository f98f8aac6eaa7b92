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


def lock_folder(root: Path) -> IO | None:
    """The folder's writer lock (`root/.lock`), or None if another process holds it. Close the returned file
    to let go."""
    lock = open(Path(root) / ".lock", "w")
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        lock.close()
        return None
    return lock
