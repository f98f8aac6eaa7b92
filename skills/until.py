"""`Until`: how a skill waits without costing the control loop a hand-off per tick (skills/base.py)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable


@dataclass(frozen=True)
class Until:
    """What a skill yields to wait: `ready()` is asked once per tick, on the control thread, and the skill
    resumes (getting its value) on the first tick it is truthy. It must only read state and take
    microseconds, since it runs inside the control period; a filter may keep state between ticks."""

    ready: Callable[[], Any]
