"""Reading a run's `.rrd` back (tests, post-mortems): which entities it holds, and a time series."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import rerun as rr


def load_chunks(path: Path) -> list:
    return rr.chunk.RrdReader(str(path)).stream().to_chunks()


def entities(chunks: list) -> set[str]:
    return {c.entity_path for c in chunks}


def scalars(chunks: list, entity: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(steps, sim_times, values[N, k]) of a Scalars entity, sorted by step."""
    steps, times, rows = [], [], []
    for c in chunks:
        if c.entity_path != entity or c.is_static:
            continue
        rb = c.to_record_batch()
        if "Scalars:scalars" not in rb.schema.names:
            continue
        steps += rb.column("step").to_pylist()
        times += (rb.column("sim_time").cast("int64").to_numpy() / 1e9).tolist()
        rows += rb.column("Scalars:scalars").to_pylist()
    order = np.argsort(steps, kind="stable")
    return (np.asarray(steps)[order], np.asarray(times, dtype=float)[order], np.asarray(rows, dtype=float)[order])


def texts(chunks: list, entity: str) -> list[str]:
    """The texts logged to `entity` (TextLog / TextDocument), in step order."""
    rows: list[tuple[int, str]] = []
    for c in chunks:
        if c.entity_path != entity:
            continue
        rb = c.to_record_batch()
        steps = rb.column("step").to_pylist() if "step" in rb.schema.names else [0] * rb.num_rows
        for name in rb.schema.names:
            if name.endswith(":text"):
                for step, t in zip(steps, rb.column(name).to_pylist()):
                    for text in t if isinstance(t, list) else [t]:
                        rows.append((step or 0, str(text)))
    rows.sort(key=lambda r: r[0])
    return [t for _, t in rows]
