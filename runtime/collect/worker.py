"""One collection episode, in a worker process (local or a Ray task): run it with recording off in a
scratch folder, and turn what it left into a record (runtime/collect/record.py)."""
from __future__ import annotations

import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from models.data.episodes import EpisodeRecord
from runtime.evaluate import EpisodeSpec


@dataclass(frozen=True)
class CollectJob:
    config: str
    overrides: tuple[str, ...]  # recording off among them
    spec: EpisodeSpec
    collection: str  # the collection's digest, into each record's meta
    code_version: str


@dataclass(frozen=True)
class CollectOutcome:
    spec: EpisodeSpec
    record: EpisodeRecord | None
    reason: str  # why there is no record ('' when there is one)
    wall_time: float

    def attempt(self) -> dict:
        """The attempt line of this episode (CollectionFolder.commit)."""
        return {"seed": self.spec.seed, "category": self.spec.category, "instance": self.spec.instance,
                "reason": self.reason, "wall_time": round(self.wall_time, 3)}


def collect_one(job: CollectJob) -> CollectOutcome:
    from runtime.collect.record import NotRecordable, episode_record
    from runtime.episode import run_episode
    from runtime.evaluate import episode_config

    t0 = time.perf_counter()
    spec = job.spec
    meta = {"seed": spec.seed, "category": spec.category, "instance": spec.instance, "collection": job.collection,
            "code_version": job.code_version}
    record, reason = None, ""
    try:
        cfg = episode_config(job.config, list(job.overrides), spec)
        with tempfile.TemporaryDirectory(prefix="collect-") as scratch:
            result = run_episode(cfg, Path(scratch))
        record = episode_record(result.task, result.verdict, cfg.arm_names, meta)
    except NotRecordable as exc:
        reason = str(exc)
    except Exception as exc:  # noqa: BLE001 - one broken episode must not end the collection
        reason = f"{type(exc).__name__}: {exc}"
    return CollectOutcome(spec, record, reason, time.perf_counter() - t0)
