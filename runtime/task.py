"""The task's state machine, as written in `robot.yaml`.

Each state runs one skill. When the skill ends (or its state times out), its outcome picks the next
state through `transitions:`; a failed or timed-out state is first retried `retries` times (the skill sees the
attempt number in `ctx.attempt`, so a pick can try its next grasp candidate). The terminal states are
`done` (the task succeeded) and `fail`."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from runtime.config.schema import TERMINALS, StateConfig, TaskConfig
from skills.base import Outcome, Result, Run, Skill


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
    def __init__(self, task: TaskConfig, make_skill: Callable[[str, StateConfig, int], Skill],
                 clock: Callable[[], float], on_transition: Callable[[Transition], None],
                 on_enter: Callable[[str, int], None]):
        self.task = task
        self._make = make_skill
        self._clock = clock
        self._on_transition = on_transition
        self._on_enter = on_enter
        self.history: list[Transition] = []
        self.end: TaskEnd | None = None
        self.current: str | None = None
        self._skill: Skill | None = None
        self._run: Run | None = None
        self._attempt = 0
        self._started = 0.0

    def start(self) -> None:
        self._enter(self.task.initial, attempt=0)

    @property
    def state_index(self) -> int:
        return list(self.task.states).index(self.current) if self.current in self.task.states else -1

    def _enter(self, name: str, attempt: int) -> None:
        st = self.task.states[name]
        self.current, self._attempt, self._started = name, attempt, self._clock()
        self._on_enter(name, attempt)
        self._skill = self._make(name, st, attempt)
        self._run = self._skill.run()

    def step(self) -> None:
        """Advance the current skill by one tick (or settle its outcome)."""
        if self.end is not None or self._run is None:
            return
        st = self.task.states[self.current]
        if self._clock() - self._started > st.timeout_s:
            self.cancel()
            self._settle(Result(Outcome.TIMED_OUT, f"timed out after {st.timeout_s:g} s"))
            return
        try:
            next(self._run)
        except StopIteration as stop:
            result = stop.value if isinstance(stop.value, Result) else Result.ok()
            self._run = None
            self._settle(result)

    def cancel(self) -> None:
        """Stop the running skill early (timeout, fault, interrupt)."""
        if self._run is not None:
            self._run.close()
            self._run = None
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
