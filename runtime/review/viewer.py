"""`runtime review --open`: the Rerun viewer installed beside this Python, on the run's recording (and the
services' recordings beside it, which the viewer merges), with the failure's blueprint and the time
cursor at the failure."""
from __future__ import annotations

import socket
import subprocess
import sys
import time
from pathlib import Path

from runtime.review.analysis import Review
from runtime.review.blueprint import failure_blueprint
from runtime.review.evidence import arms
from runtime.review.recording import Run

SERVICE_RECORDINGS = ("perception.rrd", "affordance.rrd")
CONNECT_TIMEOUT_S = 15.0


def cameras(run: Run) -> list[str]:
    named = [c["name"] for c in (run.config or {}).get("scene", {}).get("cameras", [])]
    return named or sorted({e.split("/")[3] for e in run.entities() if e.startswith("/world/cameras/") and
                            e.count("/") == 3})


def save_blueprint(run: Run, r: Review, path: Path) -> Path:
    """The failure's blueprint as an .rbl for the recording's application (the viewer applies it to it)."""
    failure_blueprint(r, arms(run), cameras(run)).save(run.application_id, path)
    return path


def viewer_command(rrd_files: list[str], rbl: Path, port: int, headless_size: str | None = None) -> list[str]:
    """The viewer on loopback only (its server would listen on every interface by default); with
    `headless_size` ("1600x1000") without a window (needs software Vulkan: Debian's mesa-vulkan-drivers)."""
    executable = Path(sys.executable).parent / "rerun"
    headless = ["--headless", "--window-size", headless_size] if headless_size else []
    return [str(executable) if executable.exists() else "rerun", "--bind", "127.0.0.1", "--port", str(port),
            *headless, *rrd_files, str(rbl)]


def _files(run: Run) -> list[str]:
    return [str(run.rrd)] + [str(p) for name in SERVICE_RECORDINGS if (p := run.rrd.with_name(name)).is_file()]


def _connect(port: int, timeout_s: float = CONNECT_TIMEOUT_S):
    """A client of the viewer at `port` once it answers (None if it does not within the timeout)."""
    from rerun.experimental import ViewerClient

    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            client = ViewerClient.connect(f"rerun+http://127.0.0.1:{port}/proxy")
            client.get_state()
            return client
        except Exception:  # noqa: BLE001 - not up yet (the SDK raises its own error types)
            time.sleep(0.5)
    return None


def screenshot(run: Run, r: Review, png: Path, size: str = "1600x1000", settle_s: float = 4.0) -> Path:
    """A PNG of what `--open` shows: the headless viewer with the failure's blueprint, the time cursor at the
    failure. Raises RuntimeError when the viewer does not come up (no software Vulkan, say)."""
    rbl = save_blueprint(run, r, run.rrd.with_name("review.rbl"))
    when = r.failure.time if r.failure is not None else r.sim_time
    port = free_port()
    viewer = subprocess.Popen(viewer_command(_files(run), rbl, port, headless_size=size), stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE, text=True)
    try:
        client = _connect(port, timeout_s=60.0)
        if client is None:
            raise RuntimeError("the headless viewer did not come up (it needs software Vulkan: "
                               "apt-get install mesa-vulkan-drivers libvulkan1)")
        deadline = time.monotonic() + 60.0
        while True:  # the viewer answers before it has loaded the recording
            try:
                client.set_time("sim_time", duration=when, play_state="paused")
                break
            except Exception:  # noqa: BLE001 - "no active recording" until it is loaded
                if time.monotonic() > deadline:
                    raise RuntimeError("the headless viewer did not load the recording") from None
                time.sleep(0.5)
        time.sleep(settle_s)  # the views draw
        png = Path(png).resolve()
        png.parent.mkdir(parents=True, exist_ok=True)
        client.save_screenshot(str(png))
        return png
    finally:
        viewer.terminate()
        try:
            viewer.wait(timeout=10)
        except subprocess.TimeoutExpired:
            viewer.kill()
            viewer.wait()


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def open_viewer(run: Run, r: Review) -> str:
    """Start the viewer (it outlives this command) and move its time cursor to the failure."""
    from rerun.experimental import ViewerClient

    rbl = save_blueprint(run, r, run.rrd.with_name("review.rbl"))
    files = _files(run)
    when = r.failure.time if r.failure is not None else r.sim_time
    port = free_port()
    subprocess.Popen(viewer_command(files, rbl, port), start_new_session=True, stdout=subprocess.DEVNULL,
                     stderr=subprocess.DEVNULL)
    shown = f"viewer on {', '.join(files)} with {rbl}"
    deadline = time.monotonic() + CONNECT_TIMEOUT_S
    while time.monotonic() < deadline:
        try:
            ViewerClient.connect(f"rerun+http://127.0.0.1:{port}/proxy").set_time(
                "sim_time", duration=when, play_state="paused")
            return f"{shown}, time cursor at {when:.2f} s"
        except Exception:  # noqa: BLE001 - not up yet (the SDK raises its own error types)
            time.sleep(0.5)
    return f"{shown}; the time cursor could not be moved (put it at {when:.2f} s)"
