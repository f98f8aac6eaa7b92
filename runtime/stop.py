"""Stopping an episode from outside (Ctrl-C, SIGTERM) without tearing a tick in half."""
from __future__ import annotations

import signal


class Interrupted(Exception):
    """A stop was requested (SIGINT/SIGTERM). Signals only set a flag that the loop checks between
    ticks, so a stop never lands in the middle of a plant step or a recording write."""


class StopFlag:
    def __init__(self) -> None:
        self.requested = False
        self.signal_name = ""

    def install(self) -> None:
        """First SIGINT/SIGTERM: stop after the current tick. A second one: the usual hard interrupt."""
        def handler(signum, frame):
            if self.requested:
                raise KeyboardInterrupt
            self.requested, self.signal_name = True, signal.Signals(signum).name

        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, handler)
