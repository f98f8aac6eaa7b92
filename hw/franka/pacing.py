"""The bridges' period: sleep to the next tick's start; a tick that overran starts the next at once."""
from __future__ import annotations

import time


class Periodic:
    def __init__(self, period_s: float) -> None:
        self.period_s = period_s
        self._deadline = time.perf_counter()

    def __call__(self) -> None:
        self._deadline += self.period_s
        now = time.perf_counter()
        if self._deadline > now:
            time.sleep(self._deadline - now)
        else:
            self._deadline = now
