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
    return [text for _, _, text in timed_texts(chunks, entity)]


def timed_texts(chunks: list, entity: str) -> list[tuple[int | None, float | None, str]]:
    """(step, sim_time in s, text) of each text logged to `entity`, in step order; None where the text
    was logged without that timeline (static, or before any time was set on its thread)."""
    rows: list[tuple[int | None, float | None, str]] = []
    for c in chunks:
        if c.entity_path != entity:
            continue
        rb = c.to_record_batch()
        steps = _column(rb, "step", lambda col: col.to_pylist())
        times = _column(rb, "sim_time", lambda col: [None if ns is None else ns / 1e9
                                                      for ns in col.cast("int64").to_pylist()])
        for name in rb.schema.names:
            if name.endswith(":text"):
                for step, time, t in zip(steps, times, rb.column(name).to_pylist()):
                    for text in t if isinstance(t, list) else [t]:
                        rows.append((step, time, str(text)))
    rows.sort(key=lambda r: r[0] or 0)
    return rows


def _column(rb, name: str, convert) -> list:
    return convert(rb.column(name)) if name in rb.schema.names else [None] * rb.num_rows
