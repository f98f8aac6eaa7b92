"""The state machine in the recording: `/task/state` (entries, as text), `/task/state_index` (a
timeline plot), `/task/phase/<state>` (each state a 0/1 span on the timeline), `/task/transitions`."""
from __future__ import annotations

import rerun as rr

from runtime.recorder import Recorder
from runtime.task import Transition


class TaskLog:
    def __init__(self, recorder: Recorder, states: list[str]):
        self.rec = recorder
        self.states = states

    def enter(self, name: str, attempt: int) -> None:
        label = name if attempt == 0 else f"{name} (retry {attempt})"
        self.rec.log("/task/state", rr.TextLog(f"enter {label}", level=rr.TextLogLevel.INFO))
        self.rec.scalars("/task/state_index", self.states.index(name))
        self._span(name, entering=True)

    def transition(self, tr: Transition) -> None:
        self._span(tr.state, entering=False)
        level = "INFO" if tr.outcome.value == "succeeded" else "WARN"
        self.rec.event(f"{tr.state} -> {tr.target}: {tr.outcome.value}" + (f" ({tr.reason})" if tr.reason else ""),
                       level, path="/task/transitions")

    def _span(self, state: str, entering: bool) -> None:
        """`/task/phase/<state>` steps 0 -> 1 on entry and 1 -> 0 on exit."""
        for value in (0.0, 1.0) if entering else (1.0, 0.0):
            self.rec.log(f"/task/phase/{state}", rr.Scalars(value))
