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


def viewer_command(rrd_files: list[str], rbl: Path, port: int) -> list[str]:
    """The viewer on loopback only (its server would listen on every interface by default)."""
    executable = Path(sys.executable).parent / "rerun"
    return [str(executable) if executable.exists() else "rerun", "--bind", "127.0.0.1", "--port", str(port),
            *rrd_files, str(rbl)]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def open_viewer(run: Run, r: Review) -> str:
    """Start the viewer (it outlives this command) and move its time cursor to the failure."""
    from rerun.experimental import ViewerClient

    rbl = save_blueprint(run, r, run.rrd.with_name("review.rbl"))
    files = [str(run.rrd)] + [str(p) for name in SERVICE_RECORDINGS if (p := run.rrd.with_name(name)).is_file()]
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
