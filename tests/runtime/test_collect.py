"""`runtime collect`: a collection killed mid-way resumes without repeating or losing a seed and leaves
valid records; the Ray path gives the same records as local processes for the same seeds; folders of
one collection merge with each seed once; training on the collected set lowers the validation loss.
Short episodes (8 s of sim time, no turn: the grasps happen, the assembly does not finish), recording off."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from models.data.episodes import FAILURE_PHASES, EpisodeStore
from objects.categories import TRAIN_CATEGORIES
from runtime.collect.collector import collect
from runtime.collect.folder import CollectionFolder, CollectionMismatch, merge
from runtime.collect.record import NotRecordable, collection_success, episode_record, failure_phase
from runtime.verdict import Verdict
from skills.task_state import TaskState

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "robot.yaml"
# No turn seam-down (skills/pick/turn.py): a turn takes ~10 s of sim time and its episode would end before the
# grasp the record needs.
SHORT = ["task.max_sim_time_s=8", "task.states.pick.params.max_turns=0"]
EPISODES = 3


def _wait_for_attempt(folder: Path, proc: subprocess.Popen, timeout_s: float = 150.0) -> None:
    attempts = folder / "attempts.jsonl"
    deadline = time.monotonic() + timeout_s
    while not (attempts.exists() and attempts.read_text().count("\n") >= 1):
        assert proc.poll() is None, "the collector ended before its first episode"
        assert time.monotonic() < deadline, "no episode finished in time"
        time.sleep(0.2)


@pytest.fixture(scope="module")
def collected(tmp_path_factory) -> Path:
    """A collection of EPISODES seeds: killed (SIGKILL, workers too) once its first episode is committed,
    left with a torn index line and an uncommitted file as a kill mid-write would, then rerun."""
    out = tmp_path_factory.mktemp("collect") / "train"
    cmd = [sys.executable, "-m", "runtime.cli", "collect", str(CONFIG), "--episodes", str(EPISODES), "--out", str(out),
           "--workers", "1", *[a for s in SHORT for a in ("--set", s)]]
    proc = subprocess.Popen(cmd, cwd=ROOT, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        _wait_for_attempt(out, proc)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    with open(out / "index.jsonl", "a") as f:
        f.write('{"format": "biassemble.episodes", "ver')
    (out / "episodes" / "000099.npz").parent.mkdir(exist_ok=True)
    (out / "episodes" / "000099.npz").write_bytes(b"half an episode")
    stats = collect(CONFIG, SHORT, EPISODES, out, workers=2, progress=False)
    assert 1 <= stats.episodes <= EPISODES - 1  # what the killed run finished is not run again
    return out


def test_a_killed_collection_resumes_with_every_seed_once_and_valid_records(collected):
    folder = CollectionFolder(collected)
    attempts = folder.attempts()
    assert sorted(a["seed"] for a in attempts) == list(range(EPISODES))
    for a in attempts:  # balanced: seed s takes the (s mod 10)-th training category
        assert a["category"] == TRAIN_CATEGORIES[a["seed"] % len(TRAIN_CATEGORIES)]
    entries = folder.store.entries()
    assert entries, [a["reason"] for a in attempts]
    assert len({e["meta"]["seed"] for e in entries}) == len(entries) == sum(a["recorded"] for a in attempts)
    assert not (collected / "episodes" / "000099.npz").exists()
    for entry, record in zip(entries, EpisodeStore(collected).records()):  # records() validates each
        assert record.success == (record.failure_phase is None)
        assert record.failure_phase in (None, *FAILURE_PHASES)
        for k in (0, 1):
            gap = np.linalg.norm(record.observed_points[k] - record.contact_points[k], axis=1).min()
            assert gap < 0.02, f"episode {entry['id']}: contact {k + 1} is {gap * 100:.1f} cm from its cloud"
            assert np.linalg.norm(record.orientations[k][:3]) == pytest.approx(1.0, abs=1e-4)
        assert np.linalg.norm(record.disassembly_dir) == pytest.approx(1.0, abs=1e-4)
        assert record.meta["verdict"]["status"] in ("failed", "succeeded")
    assert folder.identity()["instances_per_category"] == 10


def test_a_folder_of_another_collection_or_in_use_is_refused(collected):
    with pytest.raises(CollectionMismatch, match="another config"):
        collect(CONFIG, [*SHORT, "controller.gripper.speed_mps=0.05"], 1, collected, progress=False)
    with CollectionFolder(collected) as writer:
        writer.open(writer.identity())
        with pytest.raises(CollectionMismatch, match="another collector"):
            CollectionFolder(collected).open(writer.identity())


def test_ray_tasks_give_the_same_records_as_local_processes(collected, tmp_path):
    ray = pytest.importorskip("ray")
    entry = CollectionFolder(collected).store.entries()[0]
    seed = entry["meta"]["seed"]
    ray.init(num_cpus=1, include_dashboard=False, _node_ip_address="127.0.0.1", log_to_driver=False)
    try:
        collect(CONFIG, SHORT, 1, tmp_path / "ray", seed_start=seed, ray_address="local", progress=False)
    finally:
        ray.shutdown()
    [on_ray] = EpisodeStore(tmp_path / "ray").entries()

    def outcome(e: dict) -> dict:  # the code version moves whenever someone commits
        return {**{k: e[k] for k in ("parts", "success", "failure_phase")},
                "meta": {k: v for k, v in e["meta"].items() if k != "code_version"}}
    assert outcome(on_ray) == outcome(entry)
    with np.load(collected / entry["file"]) as local, np.load(tmp_path / "ray" / on_ray["file"]) as remote:
        assert sorted(local.files) == sorted(remote.files)
        for name in local.files:
            np.testing.assert_array_equal(local[name], remote[name], err_msg=name)
    # the two folders hold one collection: merged, the seed is kept once
    merged = merge(tmp_path / "merged", [collected, tmp_path / "ray"])
    assert merged["duplicates"] == 1 and merged["added"] == EPISODES
    assert merged["records"] == len(CollectionFolder(collected).store.entries())


def test_training_on_the_collected_set_lowers_the_validation_loss(collected, tmp_path):
    from models.data.affordance_data import AffordanceDataSettings
    from models.presets import tiny_affordance_config
    from models.train import TrainConfig
    from models.training_jobs import affordance_trainer, evaluate_affordance

    config = TrainConfig(steps=40, batch_size=4, val_every=40, checkpoint_every=40, seed=0, threads=1)
    data = AffordanceDataSettings(scene_points=256, target_points=256)
    trainer = affordance_trainer(EpisodeStore(collected), tmp_path, config, tiny_affordance_config(), data,
                                 val_fraction=0.5)
    records = list(EpisodeStore(collected).records())
    assert trainer.data["val"] >= 1 and trainer.data["train"] >= 1, "too few records to hold some out"
    held_out = [r for r in records if r.meta["seed"] in set(trainer.data["val_seeds"])]
    before = evaluate_affordance(trainer.model, held_out, data)["critic2_bce"]
    after = trainer.run(progress=False)["metrics"]["critic2_bce"]
    assert after < before, (before, after)
    manifest = json.loads((tmp_path / "affordance.json").read_text())
    assert manifest["data"]["collections"] == [records[0].meta["collection"]]
    assert manifest["train"]["seed"] == 0 and manifest["code_version"]


def test_labels_follow_the_papers_collection_test_at_real_size():
    def verdict(dp, dq, contacts=(), phase=None):
        return Verdict("failed", None, "", 0.0, 0.0, delta_p_m=dp, delta_q_deg=dq, bad_contacts=list(contacts),
                       failed_phase=phase)

    assert collection_success(verdict(0.04, 19.0), size_m=0.2)
    assert not collection_success(verdict(0.06, 5.0), size_m=0.2)  # 0.25 x 20 cm = 5 cm
    assert not collection_success(verdict(0.01, 21.0), size_m=0.2)
    assert not collection_success(verdict(0.01, 1.0, ["left/panda_hand-right/panda_hand"]), size_m=0.2)
    assert not collection_success(verdict(None, None), size_m=0.2)
    arms = ("left", "right")
    held_by_right = TaskState(grasped={"right": object()})
    assert failure_phase(verdict(0.3, 90, phase="pick"), held_by_right, arms) == "first_grasp"
    assert failure_phase(verdict(0.3, 90, phase="pick"), TaskState(grasped={"left": object()}), arms) == "second_grasp"
    assert failure_phase(verdict(0.3, 90, phase="align"), held_by_right, arms) == "assembly"


def test_an_episode_where_the_table_held_a_piece_is_not_recorded_as_a_two_handed_one():
    task = TaskState(plan="a plan", plan_observation="its view", parts={"left": "piece_0", "right": "piece_1"},
                     resting={"left": "piece_0"})
    verdict = Verdict("succeeded", None, "", 0.0, 0.0, delta_p_m=0.004, delta_q_deg=1.0)
    with pytest.raises(NotRecordable, match="the table held piece_0"):
        episode_record(task, verdict, ("left", "right"), {})
