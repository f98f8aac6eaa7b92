"""`runtime check --hardware` (hw/franka/preflight.py) over the sim twin: one table row per check, read
from the bridges without moving anything, and a problem where the runtime's loop could not run real-time."""
from __future__ import annotations

import pytest

import hw.franka.preflight as preflight_module
from hw.franka.preflight import preflight

pytestmark = pytest.mark.slow


def table(twin) -> tuple[bool, list[str]]:
    lines: list[str] = []
    ok = preflight(twin.spec, lines.append)
    return ok, lines


def test_the_twin_passes_and_every_arm_is_in_the_table(twin):
    ok, lines = table(twin)
    assert ok, "\n".join(lines)
    assert lines[-1] == "hardware OK"
    for arm in twin.spec.arm_names:
        rows = [line for line in lines if line.startswith(f"{arm}: ")]
        assert {r.split("  ")[0] for r in rows} >= {f"{arm}: driver", f"{arm}: mode", f"{arm}: state stream",
                                                    f"{arm}: q vs q0", f"{arm}: joint range"}
        assert all(r.endswith("ok") for r in rows), rows
    assert any(line.startswith("runtime loop: scheduling") for line in lines)


def test_a_loop_that_cannot_run_real_time_is_a_problem_naming_the_fix(twin, monkeypatch):
    monkeypatch.setattr(preflight_module, "fifo_allowed", lambda priority: False)
    ok, lines = table(twin)
    assert not ok and lines[-1] == "1 problem"
    row = next(line for line in lines if line.startswith("runtime loop: scheduling"))
    assert "refused" in row and "rtprio 40" in row and "controller.realtime_priority: null" in row
