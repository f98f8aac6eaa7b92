"""A content-addressed cache of built assets on disk.

An entry is a directory named by the SHA-256 of every input and setting that shapes it (generator
versions, parameters, input file contents). It is built in a temporary sibling directory and moved
into place with one `rename`, so an interrupted build leaves no entry (only a `.tmp-*` directory
that the next build of the same key removes) and a reader never sees half an entry. When two
builders race, the first rename wins and the other's result is discarded.
"""
from __future__ import annotations

import hashlib
import json
import os
import shutil
import uuid
from collections.abc import Callable
from pathlib import Path

CACHE_FORMAT = 1
RECORD_FILE = "record.json"


def cache_key(inputs: dict) -> str:
    canonical = json.dumps({"format": CACHE_FORMAT, **inputs}, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canonical.encode()).hexdigest()


def file_digest(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def entry_dir(cache_dir: Path, key: str) -> Path:
    return Path(cache_dir) / key[:2] / key


def is_built(cache_dir: Path, key: str) -> bool:
    return (entry_dir(cache_dir, key) / RECORD_FILE).is_file()


def build_entry(cache_dir: Path, key: str, write: Callable[[Path], dict]) -> Path:
    """Run `write(tmp_dir) -> record` (it writes the entry's files), save the record last, then move
    the directory into place atomically. Returns the entry's directory."""
    final = entry_dir(cache_dir, key)
    final.parent.mkdir(parents=True, exist_ok=True)
    for stale in final.parent.glob(f".tmp-{key}-*"):
        if not _owned_by_live_process(stale):
            shutil.rmtree(stale, ignore_errors=True)
    tmp = final.parent / f".tmp-{key}-{os.getpid()}-{uuid.uuid4().hex[:8]}"
    tmp.mkdir()
    try:
        record = write(tmp)
        with open(tmp / RECORD_FILE, "w") as handle:
            json.dump(record, handle, indent=1, sort_keys=True)
            handle.flush()
            os.fsync(handle.fileno())
        try:
            os.rename(tmp, final)
        except OSError:
            if not is_built(cache_dir, key):
                raise
            shutil.rmtree(tmp, ignore_errors=True)  # another builder won the race
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return final


def read_record(entry: Path) -> dict:
    with open(entry / RECORD_FILE) as handle:
        return json.load(handle)


def _owned_by_live_process(tmp: Path) -> bool:
    try:
        pid = int(tmp.name.split("-")[-2])
        os.kill(pid, 0)
    except (ValueError, IndexError, ProcessLookupError):
        return False
    except PermissionError:
        return True
    return pid != os.getpid()  # our own leftover is stale: that build already failed
