"""A skill's body runs here, off the control thread.

A skill is a generator (skills/base.py): each step, from one `yield` to the next, is whatever the skill
computes before it hands the tick back: a few microseconds for a motion check, seconds for a
registration or a grasp search. `SkillWorker` executes those steps on a thread of its own, so the
control loop keeps its period whatever the skill does; the loop decides whether to wait for the step
(lockstep sim) or to keep ticking beside it (real time).

Cancelling a step that is still computing (a state timeout, a stop, a lost service) raises
`SkillCancelled` inside the worker thread at its next Python instruction; a long call into native code
(a render, a solver) finishes first. Nobody waits for that: the worker is a daemon thread, and the
controller refuses commands from any thread but the current skill's (runtime/controller.py), so a
cancelled skill can never move the arms."""
from __future__ import annotations

import ctypes
import sys
import sysconfig
import threading
import time
from pathlib import Path

from hw.realtime_priority import normal_priority
from skills.base import Result, Run
from skills.until import Until

# What `activity()` reports: the innermost frame of the skill's own code or the project's, not of the
# standard library or an installed package (numpy, scipy, pydrake).
_PROJECT_ROOT = Path(__file__).resolve().parents[1]
_LIBRARY_DIRS = tuple({Path(sysconfig.get_paths()[k]).resolve() for k in ("stdlib", "purelib", "platlib")})


class SkillCancelled(BaseException):
    """Raised inside a skill's thread to end it. A BaseException, so that a skill's own
    `except Exception` does not swallow it."""


class SkillWorker:
    """One skill's generator on its own daemon thread, driven one step at a time.

    `resume()` starts a step; `busy` is true until the generator yields, returns or raises; then
    `finished` says whether it ended, with `result` or `error`. `cancel()` ends it wherever it is."""

    def __init__(self, run: Run, name: str) -> None:
        self.name = name
        self._run = run
        self._go = threading.Semaphore(0)
        self._step_done = threading.Event()
        self._step_done.set()
        self._cancelled = False
        self.busy = False
        self.finished = False
        self.until: Until | None = None  # what the skill waits for, from its last `yield Until(...)`
        self._send = None
        self.result: Result | None = None
        self.error: BaseException | None = None
        self.step_started_wall = 0.0
        self._thread = threading.Thread(target=self._main, name=f"skill:{name}", daemon=True)
        self._thread.start()

    @property
    def thread_id(self) -> int | None:
        return self._thread.ident

    # --- driven by the control thread ---------------------------------------------------------
    def resume(self, value=None) -> None:
        """Run the skill up to its next `yield` (or its end) on the worker thread; `value` is what its
        `yield` returns (the value of the `Until` it waited for)."""
        if self.busy or self.finished:
            raise RuntimeError(f"skill {self.name}: resume() while {'busy' if self.busy else 'finished'}")
        self._send, self.until = value, None
        self.busy = True
        self.step_started_wall = time.perf_counter()
        self._step_done.clear()
        self._go.release()

    def wait(self, timeout_s: float) -> bool:
        """Wait up to `timeout_s` for the current step to end; True once it has."""
        return self._step_done.wait(timeout_s)

    def computing_for_s(self) -> float:
        """Wall time the current step has been running (0 when idle)."""
        return time.perf_counter() - self.step_started_wall if self.busy else 0.0

    def cancel(self) -> None:
        """End the skill: an idle generator is closed on its own thread (its `finally` blocks run there);
        a step still computing gets `SkillCancelled` raised into it. Returns at once."""
        if self.finished or self._cancelled:
            return
        self._cancelled = True
        if self.busy:
            _raise_in_thread(self._thread.ident, SkillCancelled)
        self._go.release()  # wakes it if the step ended meanwhile (it then closes the generator)

    def activity(self) -> str:
        """Where the skill's thread is right now, as `module.py:function` of the innermost frame in the
        project's code (what a timeout reason names), or '' when it is idle."""
        if not self.busy:
            return ""
        frame = sys._current_frames().get(self._thread.ident)
        while frame is not None:  # (a generator's frame may end the chain early: its qualname names its function)
            where = _own_code(frame.f_code.co_filename)
            if where:
                return f"{where}:{frame.f_code.co_qualname} (line {frame.f_lineno})"
            frame = frame.f_back
        return "native code"

    # --- the worker thread ----------------------------------------------------------------------
    def _main(self) -> None:
        normal_priority()  # started from the control thread: not at its real-time priority
        try:
            while True:
                self._go.acquire()
                if self._cancelled:
                    self._close()
                    return
                try:
                    waiting = self._run.send(self._send)
                    self.until = waiting if isinstance(waiting, Until) else None
                except StopIteration as stop:
                    self.result = stop.value if isinstance(stop.value, Result) else Result.ok()
                    self.finished = True
                except SkillCancelled:
                    self.finished = True
                except BaseException as exc:  # noqa: BLE001 - handed to the control thread, which decides
                    self.error, self.finished = exc, True
                self.busy = False
                self._step_done.set()
                if self.finished:
                    return
        except SkillCancelled:  # landed between two steps: close the generator here, not in the GC
            self._close()
        finally:
            self.busy = False
            self._step_done.set()

    def _close(self) -> None:
        try:
            self._run.close()
        except BaseException:  # noqa: BLE001 - a cancelled skill's cleanup must not escape its thread
            pass
        self.finished = True


def _raise_in_thread(thread_id: int | None, exc_type: type[BaseException]) -> None:
    if thread_id is not None:
        ctypes.pythonapi.PyThreadState_SetAsyncExc(ctypes.c_ulong(thread_id), ctypes.py_object(exc_type))


def _own_code(filename: str) -> str:
    """`filename` relative to the project (or as it is, for a user's module elsewhere); '' for the
    standard library, installed packages and this module."""
    path = Path(filename).resolve()
    if path == Path(__file__).resolve() or filename.startswith("<"):
        return ""
    if any(path.is_relative_to(d) for d in _LIBRARY_DIRS):
        return ""
    return path.relative_to(_PROJECT_ROOT).as_posix() if path.is_relative_to(_PROJECT_ROOT) else str(path)
