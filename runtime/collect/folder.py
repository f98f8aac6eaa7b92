"""A collection folder: the episode records (models/data/episodes.py: `index.jsonl`, `episodes/`),
`attempts.jsonl` (one line per finished seed, recorded or not, so a rerun skips it) and
`collection.json` (what was collected: the config file's settings and the overrides, without the
per-episode fields and the recording, the instance pool and the label; its digest says whether two
folders hold episodes of the same collection, so that a seed names one episode across them). The digest
is of what the user asked for, not of the resolved config: a code change that adds a setting with its
default does not orphan a collection (each record names the code version it was collected with).

One collector writes here at a time (an flock on `.lock`, which a killed process lets go of). A record
is committed by its index line, then its attempt line; a seed counts as done if either names it, so a
kill between the two loses nothing and repeats nothing. Opening a folder undoes a kill mid-write
(EpisodeStore.repair, a torn attempt line)."""
from __future__ import annotations

import hashlib
import json
from pathlib import Path

from models.data.episodes import EpisodeRecord, EpisodeStore
from runtime.collect.record import COLLECT_DP_FRACTION, COLLECT_DQ_DEG
from runtime.journal import JournalFolder, append_line, drop_torn_line, read_lines

COLLECTION_FORMAT = "biassemble.collection"
COLLECTION_VERSION = 1


class CollectionMismatch(ValueError):
    """A folder that holds another collection (other config or settings) than the one asked for."""


def collection_identity(document: dict, overrides: list[str], config_path: str, instances_per_category: int) -> dict:
    """`document`: the config file as parsed YAML; `overrides`: the command line's."""
    settings = {k: v for k, v in document.items() if k not in ("seed", "recording")}
    scene = document.get("scene") or {}
    settings["scene"] = {k: v for k, v in scene.items() if k not in ("object", "placement_seed")}
    what = {"split": "train", "instances_per_category": instances_per_category,
            "label": {"dp_fraction": COLLECT_DP_FRACTION, "dq_deg": COLLECT_DQ_DEG}, "config": settings,
            "overrides": [o for o in overrides if not o.startswith("recording.")]}
    digest = hashlib.sha256(json.dumps(what, sort_keys=True).encode()).hexdigest()[:16]
    return {"format": COLLECTION_FORMAT, "version": COLLECTION_VERSION, "digest": digest,
            "config_path": config_path, **what}


class CollectionFolder(JournalFolder):
    """Use as a context manager around `open()` and the commits: it holds the writer's lock."""

    def __init__(self, root: Path):
        super().__init__(root, "collection.json")
        self.store = EpisodeStore(self.root)
        self.attempts_path = self.root / "attempts.jsonl"

    def open(self, identity: dict) -> list[str]:
        """Make the folder ready to append `identity`'s episodes; returns what a killed writer left and
        was removed. Raises CollectionMismatch if it holds another collection."""
        held = self.claim(identity, CollectionMismatch(f"{self.root}: another collector is writing to it"))
        if held is not None and held["digest"] != identity["digest"]:
            raise CollectionMismatch(
                f"{self.root} holds collection {held['digest']} ({held['config_path']} {' '.join(held['overrides'])}),"
                f" not {identity['digest']}: another config, instance pool or label; collect into another --out")
        removed = self.store.repair()
        if drop_torn_line(self.attempts_path):
            removed.append(f"{self.attempts_path.name}: torn last line")
        return removed

    def attempts(self) -> list[dict]:
        return read_lines(self.attempts_path)

    def done_seeds(self) -> set[int]:
        return {a["seed"] for a in self.attempts()} | {e["meta"]["seed"] for e in self.store.entries()}

    def counts(self) -> tuple[int, int]:
        """(records, positive records)."""
        entries = self.store.entries()
        return len(entries), sum(bool(e["success"]) for e in entries)

    def commit(self, attempt: dict, record: EpisodeRecord | None) -> None:
        """`attempt`: seed, category, instance, reason, wall_time (+ anything); `record`: its record, if any."""
        entry = {**attempt, "recorded": record is not None}
        if record is not None:
            entry.update(id=self.store.append(record), success=record.success, failure_phase=record.failure_phase)
        append_line(self.attempts_path, entry)


def merge(dest: Path, sources: list[Path]) -> dict:
    """Append to `dest` every episode of `sources` (folders of one collection) whose seed it lacks."""
    with CollectionFolder(dest) as out:
        return _merge_into(out, sources)


def _merge_into(out: CollectionFolder, sources: list[Path]) -> dict:
    added = duplicates = 0
    for src in map(CollectionFolder, sources):
        identity = src.identity()
        if identity is None:
            raise CollectionMismatch(f"{src.root}: no collection.json (not a collection folder)")
        out.open(identity)
        done = out.done_seeds()
        entries = {e["meta"]["seed"]: e for e in src.store.entries()}
        attempts = {a["seed"]: a for a in src.attempts()}
        for seed, e in entries.items():  # a record whose attempt line a kill cut off
            attempts.setdefault(seed, {"seed": seed, "category": e["meta"]["category"],
                                       "instance": e["meta"]["instance"], "reason": ""})
        for seed, attempt in sorted(attempts.items()):
            if seed in done:
                duplicates += 1
                continue
            keep = {k: v for k, v in attempt.items() if k not in ("recorded", "id", "success", "failure_phase")}
            out.commit(keep, src.store.load(entries[seed]) if seed in entries else None)
            done.add(seed)
            added += 1
    records, positives = out.counts()
    return {"added": added, "duplicates": duplicates, "records": records, "positives": positives}
