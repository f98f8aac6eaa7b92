"""Stopping child processes: SIGTERM first, SIGKILL for one that ignores it past the grace period; a child
started with `dies_with_parent` gets SIGTERM when its parent dies. Real processes."""
from __future__ import annotations

import signal
import subprocess
import sys
import time

import psutil

from hw.child_process import dies_with_parent, stop_children

IGNORES_SIGTERM = ("import signal, time; signal.signal(signal.SIGTERM, signal.SIG_IGN); print('up', flush=True); "
                   "time.sleep(60)")


def _start(code: str) -> subprocess.Popen:
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    assert child.stdout.readline().strip() == "up"  # running, handlers in place
    return child


def test_children_get_sigterm_and_a_stubborn_one_sigkill_after_the_grace_period():
    polite = _start("import time; print('up', flush=True); time.sleep(60)")
    stubborn = _start(IGNORES_SIGTERM)
    started = time.monotonic()
    codes = stop_children({"polite": polite, "stubborn": stubborn}, grace_s=0.5)
    assert codes == {"polite": -signal.SIGTERM, "stubborn": -signal.SIGKILL}
    assert 0.5 <= time.monotonic() - started < 5.0


def test_a_child_dies_with_its_parent():
    parent = _start("import subprocess, sys\n"
                    "from hw.child_process import dies_with_parent\n"
                    "c = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(60)'],"
                    " preexec_fn=dies_with_parent())\n"
                    "print('up', flush=True); print(c.pid, flush=True); c.wait()")
    grandchild = psutil.Process(int(parent.stdout.readline()))
    parent.kill()
    parent.wait()
    grandchild.wait(timeout=5)  # raises psutil.TimeoutExpired if it outlived its parent
    assert dies_with_parent() is not None  # Linux: this test ran the real prctl
