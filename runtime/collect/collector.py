"""The collection driver: the seeds not yet done in the folder, run as episodes (local processes or Ray
tasks, runtime/episode_pool.py), each committed to the folder as it ends, with a progress bar."""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import yaml

from runtime.collect.folder import CollectionFolder, collection_identity
from runtime.collect.specs import collection_specs
from runtime.collect.worker import CollectJob, collect_one

# No .rrd, no scene logging: labels do not depend on them. No set-down for the table to hold (skills/pick/rest.py):
# every episode is the paper's two-handed interaction, and one where a hand meets the other piece is a negative.
COLLECT_OVERRIDES = ("recording.enabled=false", "task.states.pick.params.max_rests=0")


@dataclass(frozen=True)
class CollectStats:
    episodes: int  # run now
    recorded: int
    positives: int
    skipped: int  # ran but left no record (no plan, a hand that never closed, an error)
    wall_s: float
    total_records: int  # in the folder now
    total_positives: int

    @property
    def episodes_per_hour(self) -> float:
        return self.episodes / self.wall_s * 3600 if self.wall_s > 0 else 0.0

    @property
    def positives_per_hour(self) -> float:
        return self.positives / self.wall_s * 3600 if self.wall_s > 0 else 0.0


def collect(config: Path, overrides: list[str], episodes: int, out: Path, workers: int | None = None,
            ray_address: str | None = None, seed_start: int = 0, instances_per_category: int = 10,
            progress: bool = True) -> CollectStats:
    """Seeds seed_start .. seed_start + episodes - 1 into `out`, skipping those already done there.
    Raises ConfigError for a bad config, CollectionMismatch for a folder of another collection."""
    from tqdm import tqdm

    from models.checkpoint import code_version
    from runtime.config import load_config
    from runtime.episode_pool import run_unordered

    overrides = [*overrides, *COLLECT_OVERRIDES]
    config = Path(config).resolve()
    load_config(config, overrides)  # a bad config is an error before anything starts
    document = yaml.safe_load(config.read_text())
    identity = collection_identity(document, overrides, str(config), instances_per_category)
    with CollectionFolder(out) as folder:
        for what in folder.open(identity):
            print(f"collect: removed {what} (left by a collector that was stopped)")
        done = folder.done_seeds()
        seeds = range(seed_start, seed_start + episodes)
        todo = [s for s in collection_specs(seeds, instances_per_category) if s.seed not in done]
        version = code_version()
        jobs = [CollectJob(str(config), tuple(overrides), s, identity["digest"], version) for s in todo]
        finished = recorded = positives = 0
        held, held_positives = folder.counts()
        t0 = time.perf_counter()
        with tqdm(total=episodes, initial=episodes - len(todo), desc="collect", unit="ep", disable=not progress) as bar:
            for outcome in run_unordered(collect_one, jobs, workers, ray_address):
                folder.commit(outcome.attempt(), outcome.record)
                finished += 1
                recorded += outcome.record is not None
                positives += bool(outcome.record is not None and outcome.record.success)
                rate = finished / (time.perf_counter() - t0) * 3600
                bar.set_postfix_str(f"{held + recorded} records, {held_positives + positives} positive, "
                                    f"{rate:.0f} ep/h")
                bar.update()
        total, total_positives = folder.counts()
    return CollectStats(finished, recorded, positives, finished - recorded, time.perf_counter() - t0,
                        total, total_positives)
