"""Real short runs to review, each made once per session (in-process, on the Drake sim): a motion-only run
that succeeds, one interrupted in its second state, a pick failure and an align failure, both forced by
the config so that they fail the same way whatever the grasps do: pick by a finger-gap check no grasp
passes, align (seed 2 picks both pieces at its first attempt) by a miss no carry closes."""
from __future__ import annotations

from pathlib import Path

import pytest

from runtime.config import load_config
from runtime.episode import run_episode
from runtime.stop import StopFlag

ROOT = Path(__file__).resolve().parents[3]
MOVE_YAML = ROOT / "configs" / "move.yaml"
ROBOT_YAML = ROOT / "robot.yaml"
# The fingers cannot stay 80 mm apart on a piece: pick fails whatever the grasps.
PICK_FAILURE = ["seed=0", "task.states.pick.params.min_finger_gap_m=0.08", "task.states.pick.retries=1",
                "task.states.pick.params.max_rests=0"]  # (no set-down for the table first: its own grasp would fail)
# The pieces carried to their alignment poses and corrected from the measured in-hand poses, then judged
# against a miss of 0.1 mm (the corrections stop at 3 mm / 2 deg): align fails on its own check.
ALIGN_FAILURE = ["seed=2", "task.states.align.params.max_miss_m=0.0001", "task.max_sim_time_s=30",
                 "task.states.pick.params.max_rests=0"]  # both arms carry their pieces (seed 2 would set one down)


def episode(tmp_path_factory, config: Path, overrides: list[str], stop: StopFlag | None = None,
            progress=None) -> Path:
    out = tmp_path_factory.mktemp("runs")
    return run_episode(load_config(config, overrides), out, stop=stop, progress=progress).run_dir


@pytest.fixture(scope="session")
def move_run(tmp_path_factory) -> Path:
    return episode(tmp_path_factory, MOVE_YAML, [])


@pytest.fixture(scope="session")
def interrupted_run(tmp_path_factory) -> Path:
    """Stopped as a Ctrl-C would stop it, as soon as its first state ends (so: in `reach`)."""
    stop = StopFlag()
    return episode(tmp_path_factory, MOVE_YAML, [], stop=stop, progress=lambda line: stop.request("SIGINT"))


@pytest.fixture(scope="session")
def pick_failure(tmp_path_factory) -> Path:
    return episode(tmp_path_factory, ROBOT_YAML, PICK_FAILURE)


@pytest.fixture(scope="session")
def align_failure(tmp_path_factory) -> Path:
    return episode(tmp_path_factory, ROBOT_YAML, ALIGN_FAILURE)
