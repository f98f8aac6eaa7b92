"""The child process that does a service's work (the clouds of a frame, a plan), one request at a time.

The service process itself never computes, so it stays free to answer, to hold or withdraw its
liveliness token and to stop on a signal; work past its deadline is stopped by killing the child, and a
fresh child takes over. Children are started by the spawn method (no copy of the service's threads or
Zenoh session) from a picklable `build` that makes the work in the child: the policy or the perception
settings are loaded there, once per child. A ready child writes a heartbeat every HEARTBEAT_S; one silent
for LOST_S cannot answer (stopped, or stuck in a call that holds its interpreter) and counts as down
until it beats again; one silent for RESTART_S (by default) is replaced."""
from __future__ import annotations

import multiprocessing
import os
import signal
import sys
import threading
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from multiprocessing.connection import Connection
from multiprocessing.process import BaseProcess
from typing import Any

from hw.child_process import die_with_parent
from transport.codec import RequestError
from transport.rpc import Handler

DEADLINE = "deadline"  # the error field of a request the service stopped at its deadline
HEARTBEAT_S = 0.1
LOST_S = 1.0
RESTART_S = 5.0
_RESPAWN_S = 1.0  # a child that keeps dying at start is restarted no more often than this
_TURN_POLL_S = 0.05


class WorkerStartError(RuntimeError):
    """The first child could not make its work (a policy that does not load...): the message says why."""


def _beat(beat: Any, parent: int) -> None:
    while os.getppid() == parent:
        beat.value = time.monotonic()
        time.sleep(HEARTBEAT_S)
    os._exit(0)  # orphaned: the service is gone


def _child_main(build: Callable[[], Handler], conn: Connection, beat: Any, parent: int) -> None:
    """The child: make the work, say ready (or why not), then answer each payload with
    ("ok", reply) | ("refused", field, problem) | ("crashed", message)."""
    die_with_parent(signal.SIGKILL)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C stops the service, and the service stops us
    try:
        work = build()
    except Exception as error:
        conn.send(("failed", str(error)))
        return
    beat.value = time.monotonic()
    threading.Thread(target=_beat, args=(beat, parent), daemon=True).start()
    conn.send(("ready", os.getpid()))
    while True:
        try:
            payload = conn.recv_bytes()
        except (EOFError, OSError):
            return
        try:
            conn.send(("ok", work(payload)))
        except RequestError as error:
            conn.send(("refused", error.field, error.problem))
        except Exception as error:  # a bad request must not end the worker either
            traceback.print_exc(file=sys.stderr)
            conn.send(("crashed", f"{type(error).__name__}: {error}"))


@dataclass(eq=False)
class _Child:
    process: BaseProcess
    conn: Connection
    beat: Any  # shared double: time.monotonic() of the last heartbeat; 0 until the child is ready
    started: float
    ready: bool = False  # its ready message was read
    job_deadline: float | None = None  # time.monotonic() by which the request it works on must end
    killed_for: str = ""  # why the service killed it, for the request it was working on


class Worker:
    """The service's side of its child. `call` runs in a server thread and blocks until the reply; `watch`
    runs in the service's main loop: it enforces deadlines, replaces dead or silent children and says
    whether the service can answer now. Build the Worker and call `watch` on a thread that outlives the
    children (the main thread): a child is killed when the thread that started it ends (PR_SET_PDEATHSIG),
    so that none outlives a service killed by SIGKILL."""

    def __init__(self, name: str, build: Callable[[], Handler], deadline_s: float,
                 restart_s: float = RESTART_S) -> None:
        self._name, self._build, self.deadline_s, self._restart_s = name, build, deadline_s, restart_s
        self._context = multiprocessing.get_context("spawn")
        self._lock = threading.Lock()  # guards _child, its fields and _stopped
        self._turn = threading.Lock()  # one request in the child at a time
        self._stopped = False
        self._child = self._spawn()

    def _spawn(self) -> _Child:
        ours, theirs = self._context.Pipe()
        beat = self._context.RawValue("d", 0.0)
        process = self._context.Process(target=_child_main, args=(self._build, theirs, beat, os.getpid()),
                                        name=f"{self._name}-worker", daemon=True)
        process.start()
        theirs.close()
        return _Child(process, ours, beat, time.monotonic())

    @property
    def pid(self) -> int | None:
        return self._child.process.pid

    def wait_ready(self, stop: threading.Event) -> None:
        """Block until the first child has made its work, or `stop` is set; WorkerStartError if it could
        not make it."""
        child = self._child
        while not stop.is_set():
            if child.conn.poll(0.1):
                self._take_ready(child)
                return

    @staticmethod
    def _take_ready(child: _Child) -> None:
        try:
            kind, value = child.conn.recv()
        except (EOFError, OSError):
            child.process.join(1.0)
            raise WorkerStartError(f"the worker exited with code {child.process.exitcode} while starting") from None
        if kind == "failed":
            raise WorkerStartError(value)
        child.ready = True

    def call(self, payload: bytes, arrived: float) -> bytes:
        """The child's reply to `payload`, which arrived at time.monotonic() `arrived`. Raises
        RequestError: the child's refusal, or field DEADLINE once `deadline_s` have passed (a child
        still working on it is killed and replaced)."""
        deadline = arrived + self.deadline_s
        while not self._turn.acquire(timeout=_TURN_POLL_S):
            if self._stopped:
                raise RequestError("", "the service is stopping")
            if time.monotonic() > deadline:
                raise self._late("while it waited for earlier requests")
        try:
            answer = self._ask(payload, deadline)
        finally:
            self._turn.release()
        kind, *rest = answer
        if kind == "ok":
            return rest[0]
        if kind == "refused":
            raise RequestError(rest[0], rest[1])
        raise RequestError("", rest[0])

    def _ask(self, payload: bytes, deadline: float) -> tuple:
        with self._lock:
            if self._stopped:
                raise RequestError("", "the service is stopping")
            child = self._child
        try:
            if not child.ready:
                if not child.conn.poll(max(0.0, deadline - time.monotonic())):
                    raise self._late("while the worker was starting")
                try:
                    self._take_ready(child)
                except WorkerStartError as error:
                    raise RequestError("", f"the worker could not start: {error}") from None
            with self._lock:
                child.job_deadline = deadline
            child.conn.send_bytes(payload)
            return child.conn.recv()
        except (EOFError, OSError):
            raise self._lost(child) from None
        finally:
            with self._lock:
                child.job_deadline = None

    def _late(self, when: str) -> RequestError:
        return RequestError(DEADLINE, f"deadline exceeded ({self.deadline_s:g} s) {when}")

    def _lost(self, child: _Child) -> RequestError:
        with self._lock:
            reason, stopped = child.killed_for, self._stopped
        if reason:
            return RequestError(DEADLINE, reason)
        if stopped:
            return RequestError("", "the service is stopping")
        child.process.join(1.0)
        return RequestError("", f"the worker exited with code {child.process.exitcode} while working on this "
                                "request; a new one is starting")

    def watch(self) -> bool:
        """Enforce the running request's deadline and replace a dead or long-silent child; True when
        the service can answer now (a ready child whose heartbeat is fresh)."""
        with self._lock:
            if self._stopped:
                return False
            child, now = self._child, time.monotonic()
            beat = child.beat.value
            if child.job_deadline is not None and now > child.job_deadline:
                reason = f"deadline exceeded ({self.deadline_s:g} s): the work was stopped and the worker restarted"
                self._replace(child, reason, killed_for=reason)
            elif not child.process.is_alive():
                if now - child.started > _RESPAWN_S:
                    self._replace(child, f"exited with code {child.process.exitcode}")
            elif beat and now - beat > self._restart_s:
                self._replace(child, f"gave no heartbeat for {self._restart_s:g} s")
            else:
                return bool(beat) and now - beat < LOST_S
            return False

    def _replace(self, child: _Child, why: str, killed_for: str = "") -> None:
        """Kill `child` and start the next; under _lock. `killed_for` goes to the request it works on."""
        child.killed_for = killed_for
        child.process.kill()
        child.process.join(1.0)
        self._child = self._spawn()
        print(f"{self._name} worker {child.process.pid}: {why}; worker {self._child.process.pid} starts",
              file=sys.stderr, flush=True)

    def stop(self) -> None:
        """Kill the child; requests waiting on it get an error reply at once."""
        with self._lock:
            self._stopped = True
            child = self._child
        child.process.kill()
        child.process.join(1.0)
