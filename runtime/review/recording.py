"""A run as `runtime review` reads it: the recording's events (every TextLog, with its level and
entity), its scalar series and camera images, the verdict (`verdict.json` beside the recording, else the
one logged into it at `/metrics/verdict`) and the resolved config (`config.yaml`, when there is one)."""
from __future__ import annotations

import json
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rerun as rr
import yaml

from runtime.recording_reader import load_chunks, scalars

IMAGE_ENTITY = "/rgb"  # the cameras' colour images: /world/cameras/<camera>/rgb


class RecordingError(Exception):
    """The recording cannot be read (missing, not an .rrd, truncated mid-message)."""


@dataclass(frozen=True)
class Event:
    time: float | None  # sim time (s); None if logged without it
    step: int | None
    level: str  # INFO, WARN, ERROR, ...
    entity: str  # /task/events, /task/transitions, ...
    text: str

    def to_dict(self) -> dict:
        return {"time": self.time, "level": self.level, "entity": self.entity, "text": self.text}


@dataclass(frozen=True)
class Image:
    time: float
    step: int
    camera: str
    media_type: str
    data: bytes  # encoded (JPEG) or raw


@dataclass
class Run:
    rrd: Path
    application_id: str
    recording_id: str
    chunks: list
    events: list[Event]
    verdict: dict
    config: dict | None

    def series(self, entity: str) -> tuple[np.ndarray, np.ndarray]:
        """(sim times, values[N, k]) of a Scalars entity; empty if it was not logged."""
        _, times, values = scalars(self.chunks, entity)
        return times, values.reshape(len(times), -1) if len(times) else np.zeros((0, 1))

    def entities(self) -> set[str]:
        return {c.entity_path for c in self.chunks}

    def skill_of(self, state: str | None) -> str | None:
        """The skill a state ran (from the config; the state's own name when there is no config)."""
        if state is None:
            return None
        states = (self.config or {}).get("task", {}).get("states", {})
        return states.get(state, {}).get("skill", state)

    def param(self, state: str, name: str):
        """A state's skill parameter as configured, None where the config does not set it."""
        states = (self.config or {}).get("task", {}).get("states", {})
        return (states.get(state, {}).get("params") or {}).get(name)

    def images(self) -> list[Image]:
        """Every camera colour image in the recording, in time order."""
        out = []
        for c in self.chunks:
            if not c.entity_path.endswith(IMAGE_ENTITY) or c.is_static:
                continue
            rb = c.to_record_batch()
            if "EncodedImage:blob" not in rb.schema.names:
                continue
            camera = c.entity_path.split("/")[-2]
            times = rb.column("sim_time").cast("int64").to_numpy() / 1e9
            steps = rb.column("step").to_numpy()
            blobs, media = rb.column("EncodedImage:blob"), rb.column("EncodedImage:media_type")
            for i in range(rb.num_rows):
                data = blobs[i].values.flatten().to_numpy(zero_copy_only=False).astype(np.uint8).tobytes()
                kind = media[i].values[0].as_py() if media[i].is_valid else "image/jpeg"
                out.append(Image(float(times[i]), int(steps[i]), camera, kind, data))
        return sorted(out, key=lambda im: im.step)


def resolve(target: Path) -> Path:
    """The .rrd of a run folder (its `recording.rrd`), or the file itself."""
    target = Path(target)
    if target.is_dir():
        target = target / "recording.rrd"
    if not target.is_file():
        raise RecordingError(f"{target}: no such recording")
    return target


def load_run(target: Path) -> Run:
    rrd = resolve(target)
    try:
        with warnings.catch_warnings():  # a file without footer (a killed run) reads fine: no warning
            warnings.simplefilter("ignore")
            reader = rr.chunk.RrdReader(str(rrd))
            stores = [s for s in reader.recordings() if s.kind == "recording"]
            chunks = load_chunks(rrd)
    except (RuntimeError, OSError, ValueError) as exc:
        raise RecordingError(f"{rrd}: not a readable recording ({' '.join(str(exc).split())})") from None
    if not stores:
        raise RecordingError(f"{rrd}: holds no recording")
    events = _events(chunks)
    verdict = _verdict(rrd.parent / "verdict.json", chunks)
    if verdict is None:
        raise RecordingError(f"{rrd}: no verdict (neither verdict.json beside it nor /metrics/verdict in it)")
    config_path = rrd.parent / "config.yaml"
    config = yaml.safe_load(config_path.read_text()) if config_path.is_file() else None
    return Run(rrd, stores[0].application_id, stores[0].recording_id, chunks, events, verdict, config)


def _events(chunks: list) -> list[Event]:
    rows: list[Event] = []
    for c in chunks:
        rb = c.to_record_batch()
        if "TextLog:text" not in rb.schema.names:
            continue
        n = rb.num_rows
        steps = rb.column("step").to_pylist() if "step" in rb.schema.names else [None] * n
        times = ([None if t is None else t / 1e9 for t in rb.column("sim_time").cast("int64").to_pylist()]
                 if "sim_time" in rb.schema.names else [None] * n)
        levels = rb.column("TextLog:level").to_pylist() if "TextLog:level" in rb.schema.names else [None] * n
        for step, time, level, texts in zip(steps, times, levels, rb.column("TextLog:text").to_pylist()):
            level = (level[0] if isinstance(level, list) and level else level) or "INFO"
            for text in texts if isinstance(texts, list) else [texts]:
                rows.append(Event(time, step, str(level), c.entity_path, str(text)))
    return sorted(rows, key=lambda e: (e.step if e.step is not None else -1))


def _verdict(path: Path, chunks: list) -> dict | None:
    """verdict.json (the final one, or the provisional one of a killed run), else the recorded one."""
    if path.is_file():
        try:
            return json.loads(path.read_text())
        except json.JSONDecodeError:
            pass
    for c in chunks:
        if c.entity_path != "/metrics/verdict":
            continue
        rb = c.to_record_batch()
        if "TextDocument:text" in rb.schema.names:
            text = rb.column("TextDocument:text").to_pylist()[-1]
            text = text[0] if isinstance(text, list) else text
            body = text.strip().removeprefix("```json").removesuffix("```")
            return json.loads(body)
    return None
