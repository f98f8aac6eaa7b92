"""Shared fixtures: the repository root and the default config; a guard against a process that will not
exit after the tests."""
from __future__ import annotations

import faulthandler
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXIT_GRACE_S = 120  # after the last test: longer than any child's stop, far shorter than CI's limit


def pytest_unconfigure(config) -> None:
    """Something left open (a Zenoh session with its callbacks, a non-daemon thread) can keep the interpreter
    from exiting once the tests are done: CI would wait out its limit with the results already printed.
    Past EXIT_GRACE_S, faulthandler's own thread (it needs no GIL) prints every thread's stack and exits 1."""
    faulthandler.dump_traceback_later(EXIT_GRACE_S, exit=True)


@pytest.fixture
def root() -> Path:
    return ROOT


@pytest.fixture
def robot_yaml() -> Path:
    return ROOT / "robot.yaml"
