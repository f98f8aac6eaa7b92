"""Real-time scheduling for the control loop's thread under the realtime clock (Linux `SCHED_FIFO`, as
libfranka asks for its own loop), and the normal policy back for a skill's worker thread.

Why: on a 2-core machine a skill's computation and any other busy process share the cores with the loop,
and the kernel's time sharing lets either delay a tick by a whole time slice. Measured here with one
CPU-bound process beside a realtime run whose skill computes in pure Python: tick jitter p99 3.1-4.1 ms
under time sharing, 0.17-0.24 ms with the loop's thread at `SCHED_FIFO` (`benchmarks/faults.py`' jitter run).

A thread started from a `SCHED_FIFO` thread inherits its policy; a skill's worker thread drops it again
(`normal_priority`), or its seconds of computation would take a core from every time-shared process of
the machine, the perception and inference services among them."""
from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from contextlib import contextmanager


@contextmanager
def fifo_priority(priority: int | None, warn: Callable[[str], None]) -> Iterator[bool]:
    """Run the calling thread under `SCHED_FIFO` at `priority` (1-99) inside the block, then restore its
    policy; yields whether it runs so. None: nothing changes. Where the OS refuses (no `rtprio` limit or
    CAP_SYS_NICE for the user, or not Linux), `warn` gets one line saying so and what to set, and the
    thread keeps the policy it had."""
    if priority is None:
        yield False
        return
    if not hasattr(os, "sched_setscheduler"):
        warn(f"controller.realtime_priority {priority}: this OS has no SCHED_FIFO; the control loop runs "
             "time-shared")
        yield False
        return
    previous = os.sched_getscheduler(0), os.sched_getparam(0)
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except OSError as exc:
        warn(f"controller.realtime_priority {priority}: the OS refused SCHED_FIFO ({exc.strerror}); the control "
             "loop runs time-shared. Allow it with an rtprio limit for this user (/etc/security/limits.conf: "
             f"'<user> - rtprio {priority}'), or set controller.realtime_priority: null")
        yield False
        return
    try:
        yield True
    finally:
        os.sched_setscheduler(0, *previous)


def fifo_allowed(priority: int = 1) -> bool:
    """Whether this process may run a thread under `SCHED_FIFO` at `priority` (tried on the calling
    thread and undone)."""
    with fifo_priority(priority, lambda _: None) as allowed:
        return allowed


def normal_priority() -> None:
    """Put the calling thread back under the default time-sharing policy, if it inherited another."""
    if hasattr(os, "sched_setscheduler") and os.sched_getscheduler(0) != os.SCHED_OTHER:
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
