"""The task's state machine, as written in `robot.yaml`.

Each state runs one skill, its body on a worker thread (runtime/skill_worker.py). When the skill ends (or
its state times out), its outcome picks the next state through `transitions:`; a failed or timed-out state
is first retried `retries` times (the skill sees the attempt number in `ctx.attempt`, so a pick can try its
next grasp candidate). The terminal states are `done` (the task succeeded) and `fail`."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from runtime.config.schema import TERMINALS, StateConfig, TaskConfig
from runtime.skill_worker import SkillWorker
from skills.base import Outcome, Result, Skill


@dataclass(frozen=True)
class Transition:
    time: float
    state: str
    attempt: int
    outcome: Outcome
    reason: str
    target: str  # next state, or a terminal ("done"/"fail"), or the same state on a retry


@dataclass(frozen=True)
class TaskEnd:
    succeeded: bool
    last_state: str
    reason: str


class TaskMachine:
    """Drives the current state's skill one tick at a time; the skill's body runs on a `SkillWorker`
    thread, so the control loop decides whether to wait for a step (lockstep) or tick beside it.

    Per tick the loop calls `begin_tick()` (check the state's timeout on the task clock, then resume the
    skill), and `end_tick()` once `busy` is false (settle a skill that ended). While a step computes,
    `check_computation()` cancels one that has run past its limit."""

    def __init__(self, task: TaskConfig, make_skill: Callable[[str, StateConfig, int], Skill],
                 clock: Callable[[], float], on_transition: Callable[[Transition], None],
                 on_enter: Callable[[str, int], None],
                 on_worker: Callable[[int | None], None] = lambda thread_id: None, realtime: bool = False):
        self.task = task
        self.realtime = realtime  # the robot's clock goes on while a skill computes (runtime/loop.py)
        self._make = make_skill
        self._clock = clock
        self._on_transition = on_transition
        self._on_enter = on_enter
        self._on_worker = on_worker  # told which thread may command the arms (None: only the control thread)
        self.history: list[Transition] = []
        self.end: TaskEnd | None = None
        self.current: str | None = None
        self._skill: Skill | None = None
        self._worker: SkillWorker | None = None
        self._attempt = 0
        self._started = 0.0

    def start(self) -> None:
        self._enter(self.task.initial, attempt=0)

    @property
    def state_index(self) -> int:
        return list(self.task.states).index(self.current) if self.current in self.task.states else -1

    @property
    def busy(self) -> bool:
        """A skill step is running on the worker thread."""
        return self._worker is not None and self._worker.busy

    def activity(self) -> str:
        """What the running step is computing (module:function), '' when idle."""
        return self._worker.activity() if self._worker is not None else ""

    def _enter(self, name: str, attempt: int) -> None:
        st = self.task.states[name]
        self.current, self._attempt, self._started = name, attempt, self._clock()
        self._on_enter(name, attempt)
        self._skill = self._make(name, st, attempt)
        self._worker = SkillWorker(self._skill.run(), f"{name}#{attempt}")
        self._on_worker(self._worker.thread_id)

    def begin_tick(self) -> None:
        """Hand the skill one tick: resume it on its thread, unless its state has timed out or it waits
        for an `Until` that does not hold yet."""
        if self.end is not None or self._worker is None or self._worker.busy:
            return
        st = self.task.states[self.current]
        if self._clock() - self._started > st.timeout_s:
            self.cancel()
            self._settle(Result(Outcome.TIMED_OUT, f"timed out after {st.timeout_s:g} s"))
            return
        until = self._worker.until
        if until is None:
            self._worker.resume()
        elif value := until.ready():  # asked here, on the control thread: no hand-off while it waits
            self._worker.resume(value)

    def wait(self, timeout_s: float) -> bool:
        """Wait up to `timeout_s` (wall) for the running step; True when none is running."""
        return self._worker is None or self._worker.wait(timeout_s)

    def end_tick(self) -> None:
        """Settle the skill's outcome if its last step ended it. An exception from the skill propagates."""
        w = self._worker
        if self.end is not None or w is None or w.busy or not w.finished:
            return
        self._worker = None
        self._on_worker(None)
        if w.error is not None:
            raise w.error
        self._settle(w.result or Result.ok())

    def check_computation(self) -> None:
        """Cancel a step computing past its limit: under the realtime clock its state's `timeout_s`
        (robot time, which goes on while the skill computes); in lockstep, where robot time stands still,
        `task.compute_timeout_s` of wall time for the one computation."""
        w = self._worker
        if self.end is not None or w is None or not w.busy:
            return
        st = self.task.states[self.current]
        if self.realtime:
            over, limit = self._clock() - self._started > st.timeout_s, f"{st.timeout_s:g} s"
        else:
            over = w.computing_for_s() > self.task.compute_timeout_s
            limit = f"task.compute_timeout_s = {self.task.compute_timeout_s:g} s of computing"
        if over:
            doing = w.activity()
            self.cancel()
            self._settle(Result(Outcome.TIMED_OUT, f"timed out after {limit}, still running {doing}"))

    def step(self) -> None:
        """One whole tick, waiting for the skill (tests and tools that own no control loop)."""
        self.begin_tick()
        while not self.wait(1.0):
            self.check_computation()
        self.end_tick()

    def cancel(self) -> None:
        """Stop the running skill early (timeout, fault, interrupt); returns at once."""
        if self._worker is not None:
            self._worker.cancel()
            self._worker = None
            self._on_worker(None)
            self._skill.abort()

    def _settle(self, result: Result) -> None:
        name, st = self.current, self.task.states[self.current]
        retry = result.outcome != Outcome.SUCCEEDED and self._attempt < st.retries
        default = "done" if result.outcome == Outcome.SUCCEEDED else "fail"
        target = name if retry else st.transitions.get(result.outcome.value, default)
        tr = Transition(self._clock(), name, self._attempt, result.outcome, result.reason, target)
        self.history.append(tr)
        self._on_transition(tr)
        if retry:
            self._enter(name, self._attempt + 1)
        elif target in TERMINALS:
            self.end = TaskEnd(target == "done", name, result.reason)
            self.current = target
        else:
            self._enter(target, attempt=0)
