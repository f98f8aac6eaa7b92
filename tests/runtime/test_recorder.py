"""The recorder from two threads at once (the control loop ticks while a skill logs on its worker thread):
nothing buffered is lost, and what the worker logs carries the loop's step and sim_time although Rerun's
time is per thread and only the control thread sets it."""
from __future__ import annotations

import queue
import threading

import numpy as np
import pytest

from hw.types import CameraIntrinsics, ColourImage
from runtime.recorder import Recorder
from runtime.recording_reader import entities, load_chunks, scalars, timed_texts

PERIOD_S = 0.002


def test_events_logged_from_another_thread_carry_the_loops_time(tmp_path):
    path = tmp_path / "recording.rrd"
    rec = Recorder(path, "test_recorder", "two-threads", ("left",), ["overhead"], flush_every=7)
    asks: queue.SimpleQueue = queue.SimpleQueue()
    done: queue.SimpleQueue = queue.SimpleQueue()

    def worker() -> None:  # logs an event for each tick it is told of, and scalars meanwhile
        while (step := asks.get()) is not None:
            rec.event(f"worker at {step}")
            rec.scalars("/worker/value", float(step))
            done.put(step)

    thread = threading.Thread(target=worker)
    thread.start()
    for step in range(60):
        rec.set_time(step, step * PERIOD_S)
        rec.scalars("/loop/value", float(step))
        if step % 3 == 0:
            asks.put(step)
            assert done.get(timeout=5) == step
        rec.tick_done()
    asks.put(None)
    thread.join()
    rec.close()

    chunks = load_chunks(path)
    events = timed_texts(chunks, "/task/events")
    assert [text for _, _, text in events] == [f"worker at {s}" for s in range(0, 60, 3)]
    for step, sim_time, text in events:
        assert text == f"worker at {step}"
        assert sim_time == pytest.approx(step * PERIOD_S, abs=1e-9)
    steps, _, values = scalars(chunks, "/loop/value")
    assert list(steps) == list(range(60)) and np.allclose(values[:, 0], np.arange(60))
    steps, times, _ = scalars(chunks, "/worker/value")
    assert list(steps) == list(range(0, 60, 3)) and np.allclose(times, steps * PERIOD_S)


def test_buffered_rows_from_two_threads_all_arrive(tmp_path):
    path = tmp_path / "recording.rrd"
    rec = Recorder(path, "test_recorder", "concurrent", ("left",), [], flush_every=5)
    rows_per_thread = 2000

    def log_rows(entity: str) -> None:
        for i in range(rows_per_thread):
            rec.scalars(entity, float(i))
            rec.tick_done()  # flushes now and then, while the other thread appends

    threads = [threading.Thread(target=log_rows, args=(f"/thread_{n}",)) for n in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    rec.close()

    chunks = load_chunks(path)
    for n in range(2):
        _, _, values = scalars(chunks, f"/thread_{n}")
        assert sorted(values[:, 0]) == list(range(rows_per_thread))


def test_a_colour_image_is_recorded_without_depth_or_labels(tmp_path):
    path = tmp_path / "recording.rrd"
    rec = Recorder(path, "test_recorder", "colour", ("left",), ["overhead"])
    rec.set_time(5, 0.01)
    image = ColourImage(camera="overhead", time=0.01, rgb=np.zeros((20, 30, 3), np.uint8),
                        intrinsics=CameraIntrinsics(30, 20, 25.0, 25.0, 14.5, 9.5), X_WC=np.eye(4))
    rec.image(image)
    assert rec.last_image_time("overhead") == pytest.approx(0.01)
    assert rec.last_image_time("side") == -np.inf
    rec.close()

    found = entities(load_chunks(path))
    assert "/world/cameras/overhead/rgb" in found
    assert not {"/world/cameras/overhead/depth", "/world/cameras/overhead/labels"} & found
