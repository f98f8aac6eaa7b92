"""The local episode pool (runtime/episode_pool.py): a SIGTERM to the driver stops its worker processes
too, where by default they ran on, orphaned, after the driver was gone."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

DRIVER = """
import os, sys, time
from pathlib import Path
from runtime.episode_pool import run_unordered

def job(folder):
    (Path(folder) / str(os.getpid())).touch()
    time.sleep(60)

if __name__ == "__main__":
    list(run_unordered(job, [sys.argv[1]] * 2, workers=2))
"""


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def test_a_sigterm_to_the_driver_stops_its_workers(tmp_path: Path):
    script = tmp_path / "driver.py"
    script.write_text(DRIVER)
    folder = tmp_path / "pids"
    folder.mkdir()
    root = Path(__file__).resolve().parents[2]
    driver = subprocess.Popen([sys.executable, str(script), str(folder)], cwd=tmp_path,
                              env={**os.environ, "PYTHONPATH": f"{root}:{tmp_path}"}, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 60
    while len(list(folder.iterdir())) < 2 and time.monotonic() < deadline:
        time.sleep(0.1)
    workers = [int(p.name) for p in folder.iterdir()]
    assert len(workers) == 2, "the workers did not start"
    driver.send_signal(signal.SIGTERM)
    _, err = driver.communicate(timeout=30)
    assert driver.returncode != 0 and b"KeyboardInterrupt" in err
    deadline = time.monotonic() + 10
    while any(_alive(pid) for pid in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(_alive(pid) for pid in workers)
