"""Where a batch of episode jobs runs: local worker processes (spawn; each builds its own backend), or
Ray tasks on a cluster (`--ray ADDRESS|auto|local`). Both call the same job function with the same job,
so the same seeds give the same episodes on either path; results come back as they finish.

Ray is imported only on the Ray path (it starts servers that listen beyond loopback, see STACK.md).
`local` starts a private Ray instance on this machine (loopback address, no dashboard) for the length of
the batch; any other address connects to a running cluster (`auto`: the one `ray start` made here or
RAY_ADDRESS names). A Ray instance already initialised in this process (a test's) is used as it is."""
from __future__ import annotations

import multiprocessing as mp
import os
import signal
import threading
from contextlib import contextmanager
from pathlib import Path
from typing import Callable, Iterator, TypeVar

J = TypeVar("J")
R = TypeVar("R")

TASKS_PER_WORKER = 4  # a worker process is replaced after this many episodes (Drake/VTK memory does not all return)


def default_workers() -> int:
    return os.cpu_count() or 1


def run_unordered(fn: Callable[[J], R], jobs: list[J], workers: int | None = None,
                  ray_address: str | None = None) -> Iterator[R]:
    """`fn(job)` for every job, `workers` at a time (default: the cores here, or the cluster's CPUs on
    Ray), yielding each result as it finishes. `fn` must be a module-level function."""
    if not jobs:
        return
    if ray_address is None:
        yield from _local(fn, jobs, workers)
    else:
        yield from _ray(fn, jobs, workers, ray_address)


def _local(fn: Callable[[J], R], jobs: list[J], workers: int | None) -> Iterator[R]:
    workers = max(1, min(workers or default_workers(), len(jobs)))
    with _sigterm_interrupts(), mp.get_context("spawn").Pool(workers, maxtasksperchild=TASKS_PER_WORKER) as pool:
        yield from pool.imap_unordered(fn, jobs)


@contextmanager
def _sigterm_interrupts() -> Iterator[None]:
    """SIGTERM to this process (a scheduler's stop, `kill`) raises KeyboardInterrupt as Ctrl-C does, so the
    pool is left through its `terminate()` and its workers stop too (each halts its episode and writes
    its verdict). Left to its default, SIGTERM ends this process alone and the workers run on, orphaned."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum, frame) -> None:
        raise KeyboardInterrupt(signal.Signals(signum).name)

    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _in_dir(cwd: str, fn: Callable[[J], R], job: J) -> R:
    """Run `fn(job)` from the driver's folder where this node has it (the object cache and relative
    config paths resolve from there, as in a local run)."""
    if Path(cwd).is_dir():
        os.chdir(cwd)
    return fn(job)


def connect_ray(address: str, workers: int | None) -> bool:
    """Initialise Ray for `address` unless it already is; True if this call started it (and so must shut
    it down)."""
    import ray

    if ray.is_initialized():
        return False
    if address == "local":
        ray.init(num_cpus=workers or default_workers(), include_dashboard=False, _node_ip_address="127.0.0.1",
                 log_to_driver=False)
    else:
        ray.init(address=address, log_to_driver=False)
    return True


def _ray(fn: Callable[[J], R], jobs: list[J], workers: int | None, address: str) -> Iterator[R]:
    import ray

    started = connect_ray(address, workers)
    try:
        task = ray.remote(num_cpus=1, max_calls=TASKS_PER_WORKER)(_in_dir)
        cap = max(1, min(workers or int(ray.cluster_resources().get("CPU", 1)), len(jobs)))
        cwd, queue, pending = os.getcwd(), list(reversed(jobs)), []
        while queue or pending:
            while queue and len(pending) < cap:
                pending.append(task.remote(cwd, fn, queue.pop()))
            done, pending = ray.wait(pending, num_returns=1)
            yield ray.get(done[0])
    finally:
        if started:
            ray.shutdown()
