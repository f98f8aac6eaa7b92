"""Stopping an episode from outside (Ctrl-C, SIGTERM) without tearing a tick in half.

Signals only set flags; the control loop checks them every period of wall time, whatever the skill is
computing (runtime/loop.py). The first signal stops the episode: the arms are halted through the
trajectory generator, the recording closed and the verdict written. A second one skips the rest of the
halt (the verdict is still written). Only a third gets Python's hard `KeyboardInterrupt`."""
from __future__ import annotations

import os
import signal


class Interrupted(Exception):
    """A stop was requested (SIGINT/SIGTERM)."""


class StopFlag:
    def __init__(self) -> None:
        self.requested = False  # end the episode: halt the arms, write the verdict
        self.skip_halt = False  # a second signal: stop halting, write the verdict now
        self.signal_name = ""
        self.count = 0

    def request(self, reason: str) -> None:
        self.requested, self.signal_name = True, self.signal_name or reason

    def install(self) -> None:
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._handle)

    def _handle(self, signum, frame) -> None:
        name = signal.Signals(signum).name
        self.count += 1
        if self.count == 1:
            self.request(name)
            _say(f"{name}: stopping: halting the arms, then writing the verdict (again to skip the halt)")
        elif self.count == 2:
            self.skip_halt = True
            _say(f"{name}: skipping the rest of the halt, writing the verdict (again to abort at once)")
        else:
            for sig in (signal.SIGINT, signal.SIGTERM):
                signal.signal(sig, signal.SIG_DFL)
            raise KeyboardInterrupt


def _say(text: str) -> None:
    """Straight to the terminal: `print` inside a signal handler can collide with a print it interrupted."""
    os.write(2, (text + "\n").encode())
