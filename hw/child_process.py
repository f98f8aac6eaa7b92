"""Child processes the runtime starts and owns (the sim twin of the robot bridges, the perception and
inference services, a service's workers): they die with their parent, and are stopped with a grace period."""
from __future__ import annotations

import ctypes
import signal
import subprocess
import sys
import time
from collections.abc import Callable

STOP_GRACE_S = 5.0


def die_with_parent(sig: int = signal.SIGTERM) -> None:
    """Called in the child: it gets `sig` when its parent dies, even by SIGKILL (Linux prctl; nothing
    elsewhere)."""
    if sys.platform.startswith("linux"):
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, sig)  # PR_SET_PDEATHSIG


def dies_with_parent() -> Callable[[], None] | None:
    """`subprocess.Popen`'s `preexec_fn` that ties the child's life to its parent's (None off Linux)."""
    return die_with_parent if sys.platform.startswith("linux") else None


def stop_children(children: dict[str, subprocess.Popen], grace_s: float = STOP_GRACE_S) -> dict[str, int]:
    """SIGTERM every child, SIGKILL those still running after `grace_s`; their exit codes."""
    for child in children.values():
        if child.poll() is None:
            child.send_signal(signal.SIGTERM)
    deadline = time.monotonic() + grace_s
    codes = {}
    for name, child in children.items():
        try:
            codes[name] = child.wait(max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            child.kill()
            codes[name] = child.wait()
    return codes
