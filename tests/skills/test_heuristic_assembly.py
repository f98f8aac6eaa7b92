"""The heuristic (camera only) on a real fractured object: a bottle broken in two, from the novel-instance
split. It registers both pieces on the table, grasps them, measures them in the hands and assembles them;
the verdict, computed from the simulator's poses, says how close they came. One seeded scene, chosen as
one the heuristic assembles (benchmarks and `runtime eval` measure the rate)."""
from __future__ import annotations

from pathlib import Path

from runtime.config import load_config
from runtime.episode import run_episode

ROOT = Path(__file__).resolve().parents[2]
SCENE = ["seed=11", "scene.placement_seed=11", "scene.object.category=Bottle", "scene.object.instance=2",
         "recording.enabled=false"]


def test_the_heuristic_assembles_a_bottle_from_the_camera_alone(tmp_path):
    v = run_episode(load_config(ROOT / "robot.yaml", SCENE), tmp_path).verdict
    assert [t["state"] for t in v.transitions if t["outcome"] == "succeeded"] == ["pick", "align", "assemble"], \
        v.transitions
    # Within 1 cm; turned ~18 deg about the bottle's near-symmetric axis, so assembled by the paper's
    # metric (30 deg), not strictly (10 deg).
    assert v.delta_p_m < 0.015 and v.delta_q_deg < 30.0, (v.delta_p_m, v.delta_q_deg)
    assert v.success_paper and v.status == "succeeded"
