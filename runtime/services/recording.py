"""A service's own Rerun stream: same application id and recording id as the runtime, so the viewer
merges the service's .rrd into the run's recording."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import rerun as rr

APPLICATION_ID = "biassemble"


def open_service_recording(recording_id: str | None, rrd: Path | None) -> rr.RecordingStream | None:
    """None when no .rrd was asked for (the service then logs nothing)."""
    if rrd is None:
        return None
    stream = rr.RecordingStream(APPLICATION_ID, recording_id=recording_id)
    rrd.parent.mkdir(parents=True, exist_ok=True)
    stream.save(str(rrd))
    return stream


def close_service_recording(stream: rr.RecordingStream | None) -> None:
    if stream is not None:
        stream.flush()
        stream.disconnect()


def part_colour(index: int) -> tuple[int, int, int]:
    """A fixed, distinct colour per part index."""
    palette = [(230, 97, 1), (94, 60, 153), (27, 158, 119), (231, 41, 138), (102, 166, 30), (230, 171, 2)]
    return palette[index % len(palette)]


def score_colours(scores: np.ndarray) -> np.ndarray:
    """Affordance scores in [0, 1] -> RGB uint8, blue (0) through red (1)."""
    s = np.clip(np.asarray(scores, dtype=np.float64), 0.0, 1.0)[:, None]
    low, high = np.array([49, 54, 149]), np.array([215, 48, 39])
    return (low + (high - low) * s).astype(np.uint8)
