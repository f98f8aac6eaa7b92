"""The heuristic (camera only) on a real fractured object: a bottle broken in two, from the novel-instance
split. It registers both pieces on the table, grasps them, measures them in the hands and assembles them;
the verdict, computed from the simulator's poses, says how close they came. One seeded scene, chosen as
one the heuristic assembles (benchmarks and `runtime eval` measure the rate). The run is recorded, and
every commanded joint sample in the recording is checked against the Panda's limits."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hw.panda import limits as panda
from runtime.config import load_config
from runtime.episode import run_episode
from runtime.recording_reader import load_chunks, scalars

ROOT = Path(__file__).resolve().parents[2]
SCENE = ["seed=11", "scene.placement_seed=11", "scene.object.category=Bottle", "scene.object.instance=2"]


@pytest.fixture(scope="module")
def episode(tmp_path_factory):
    cfg = load_config(ROOT / "robot.yaml", SCENE)
    return cfg, run_episode(cfg, tmp_path_factory.mktemp("heuristic_bottle"))


def test_the_heuristic_assembles_a_bottle_from_the_camera_alone(episode):
    v = episode[1].verdict
    assert [t["state"] for t in v.transitions if t["outcome"] == "succeeded"] == ["pick", "align", "assemble"], \
        v.transitions
    assert v.delta_p_m < 0.015 and v.delta_q_deg < 30.0, (v.delta_p_m, v.delta_q_deg)
    assert v.success_paper and v.status == "succeeded"


def limit_violations(rrd: Path, cfg) -> list[str]:
    """What in a recording's commanded joint samples (every tick) breaks a limit: a position within the
    config's margin of the Panda's range, a velocity, acceleration or jerk (finite differences of the
    commanded velocities, which average the true ones over a tick) above the datasheet's."""
    chunks = load_chunks(rrd)
    dt = 1.0 / cfg.controller.rate_hz
    slack = 1e-6
    found = []
    for arm in cfg.arm_names:
        steps, _, q = scalars(chunks, f"/joints/{arm}/q/commanded")
        steps_v, _, dq = scalars(chunks, f"/joints/{arm}/dq/commanded")
        assert len(q) > 100 and np.array_equal(steps, steps_v), f"{arm}: commanded joints not logged every tick"
        assert np.all(np.diff(steps) == 1), f"{arm}: ticks missing from the recording"
        ddq = np.diff(dq, axis=0) / dt
        dddq = np.diff(ddq, axis=0) / dt
        checks = [("position below the margin", panda.Q_MIN + cfg.limits.position_margin_rad - q),
                  ("position above the margin", q - (panda.Q_MAX - cfg.limits.position_margin_rad)),
                  ("velocity", np.abs(dq) - panda.DQ_MAX * (1 + slack)),
                  ("acceleration", np.abs(ddq) - panda.DDQ_MAX * (1 + 1e-3)),
                  ("jerk", np.abs(dddq) - panda.DDDQ_MAX * (1 + 1e-3))]
        for what, excess in checks:
            over = excess > slack
            if over.any():
                tick, joint = np.argwhere(over)[0]
                found.append(f"{arm} joint {joint + 1}: {what} exceeded by {excess[tick, joint]:.4g} at step "
                             f"{steps[tick]} ({int(over.sum())} samples)")
    return found


def test_every_commanded_sample_keeps_the_pandas_limits(episode):
    cfg, result = episode
    assert result.rrd is not None and result.rrd.exists()
    assert limit_violations(result.rrd, cfg) == []
