"""A service's own Rerun stream: same application id and recording id as the runtime, so the viewer
merges the service's .rrd into the run's recording."""
from __future__ import annotations

from pathlib import Path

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

