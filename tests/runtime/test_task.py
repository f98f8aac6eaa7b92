"""The task state machine: transitions follow outcomes, timeouts and retries work, terminals end it."""
from __future__ import annotations

from runtime.config.schema import TaskConfig
from runtime.task import TaskMachine
from skills.base import Outcome, Result, Skill


class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


class Scripted(Skill):
    """Runs for `ticks` ticks, then returns the outcome scripted for this attempt."""

    skill, impl = "scripted", "test"

    def __init__(self, params, ctx, outcome: Result, ticks: int, log: list):
        super().__init__(params, ctx)
        self.outcome, self.ticks, self.log = outcome, ticks, log

    def run(self):
        for _ in range(self.ticks):
            yield
        return self.outcome

    def abort(self):
        self.log.append("aborted")


def machine(states: dict, scripts: dict, clock: Clock, log: list) -> TaskMachine:
    task = TaskConfig.model_validate({"initial": next(iter(states)), "states": states})

    def make(name, st, attempt):
        outcome, ticks = scripts[name][min(attempt, len(scripts[name]) - 1)]
        log.append(f"{name}#{attempt}")
        return Scripted(None, None, outcome, ticks, log)

    return TaskMachine(task, make, clock, lambda tr: None, lambda n, a: None)


def drive(m: TaskMachine, clock: Clock, dt: float = 0.01, limit: int = 10000) -> None:
    m.start()
    for _ in range(limit):
        if m.end is not None:
            return
        m.step()
        clock.t += dt


def st(**kw):
    base = {"skill": "move", "transitions": {"succeeded": "done", "failed": "fail", "timed_out": "fail"}}
    base.update(kw)
    return base


def test_transitions_follow_outcomes():
    clock, log = Clock(), []
    m = machine({"a": st(transitions={"succeeded": "b", "failed": "fail"}), "b": st()},
                {"a": [(Result.ok(), 3)], "b": [(Result.ok(), 1)]}, clock, log)
    drive(m, clock)
    assert m.end.succeeded and [t.state for t in m.history] == ["a", "b"]


def test_failure_retries_then_takes_failed_branch():
    clock, log = Clock(), []
    m = machine({"pick": st(retries=2, transitions={"succeeded": "done", "failed": "recover"}), "recover": st()},
                {"pick": [(Result.fail("slipped"), 2)], "recover": [(Result.fail("gave up"), 1)]}, clock, log)
    drive(m, clock)
    assert log == ["pick#0", "pick#1", "pick#2", "recover#0"]
    assert not m.end.succeeded and m.end.last_state == "recover"
    assert [t.target for t in m.history] == ["pick", "pick", "recover", "fail"]


def test_retry_can_succeed():
    clock, log = Clock(), []
    m = machine({"pick": st(retries=5)}, {"pick": [(Result.fail("x"), 1), (Result.fail("y"), 1), (Result.ok(), 1)]},
                clock, log)
    drive(m, clock)
    assert m.end.succeeded and log == ["pick#0", "pick#1", "pick#2"]


def test_timeout_closes_the_skill_and_names_the_state():
    clock, log = Clock(), []
    m = machine({"align": st(timeout_s=0.5)}, {"align": [(Result.ok(), 10**6)]}, clock, log)
    drive(m, clock)
    assert not m.end.succeeded and m.end.last_state == "align"
    assert m.history[-1].outcome == Outcome.TIMED_OUT and "0.5" in m.history[-1].reason
    assert "aborted" in log
    assert 0.5 < clock.t < 0.6


def test_a_skill_waiting_on_until_is_not_resumed_until_it_holds_and_gets_its_value():
    from skills.until import Until

    clock, resumed, got = Clock(), [], []

    class Waits(Skill):
        skill, impl = "scripted", "test"

        def run(self):
            resumed.append(clock.t)
            got.append((yield Until(lambda: clock.t >= 0.05 and "ready")))
            resumed.append(clock.t)
            return Result.ok()

    task = TaskConfig.model_validate({"initial": "w", "states": {"w": st()}})
    m = TaskMachine(task, lambda name, st_, attempt: Waits(None, None), clock, lambda tr: None, lambda n, a: None)
    drive(m, clock)
    assert m.end.succeeded
    assert resumed == [0.0, 0.05] and got == ["ready"], "resumed once, on the first tick it held"
