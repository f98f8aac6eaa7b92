"""The shipped checkpoint (models/ship.py): a training folder shipped as weights and manifests that load
by default, a manifest that must match its weights, and the checkpoint in models/weights/ itself."""
import json

import numpy as np
import pytest
import torch

from models.checkpoint import CheckpointError, file_sha256
from models.data.synthetic import synthetic_cut_box_pairs
from models.policy import LearnedPolicy
from models.presets import tiny_shape_config
from models.ship import KINDS, SHIPPED, ship_checkpoints
from models.train import TrainConfig
from models.training_jobs import shape_trainer
from tests.models.learned_helpers import observation as _observation
from tests.models.learned_helpers import train_tiny_checkpoints

@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    return train_tiny_checkpoints(tmp_path_factory.mktemp("train"))


def test_a_shipped_folder_plans_as_its_training_folder_did_with_the_weights_only(trained, tmp_path):
    manifests = ship_checkpoints(trained, tmp_path / "weights")
    for kind in KINDS:
        state = torch.load(tmp_path / "weights" / f"{kind}.pt", weights_only=False)
        assert set(state) == {"model", "step"}  # no optimizer, no scheduler
        assert manifests[kind]["weights_sha256"] == file_sha256(tmp_path / "weights" / f"{kind}.pt")
        assert manifests[kind]["shipped_from"] == str(trained)
    obs = _observation()
    shipped = LearnedPolicy.from_checkpoints(tmp_path / "weights", threads=1).plan(
        obs, ("left", "right"), np.random.default_rng(3))
    original = LearnedPolicy.from_checkpoints(trained, threads=1).plan(obs, ("left", "right"), np.random.default_rng(3))
    for arm in ("left", "right"):
        np.testing.assert_array_equal(shipped.grasps[arm].X_WG, original.grasps[arm].X_WG)
    np.testing.assert_array_equal(shipped.alignment, original.alignment)


def test_weights_that_do_not_match_their_manifest_are_refused(trained, tmp_path):
    ship_checkpoints(trained, tmp_path)
    path = tmp_path / "affordance.pt"
    data = bytearray(path.read_bytes())
    data[-1] ^= 0xFF
    path.write_bytes(bytes(data))
    with pytest.raises(CheckpointError, match="affordance.pt: SHA-256 .* does not match .*weights_sha256"):
        LearnedPolicy.from_checkpoints(tmp_path)


def test_a_shipped_folder_is_not_resumed_from(trained, tmp_path):
    ship_checkpoints(trained, tmp_path)
    pairs = synthetic_cut_box_pairs(4)
    with pytest.raises(ValueError, match="weights only"):
        shape_trainer(pairs, tmp_path, TrainConfig(steps=4, batch_size=2, threads=1),
                      tiny_shape_config()).run(resume=True, progress=False)


def test_shipping_needs_both_checkpoints(tmp_path):
    with pytest.raises(CheckpointError, match="shape_model.json.*train both first"):
        ship_checkpoints(tmp_path / "nothing", tmp_path / "out")


def test_the_shipped_checkpoint_matches_its_manifests_and_names_its_data():
    for kind in KINDS:
        manifest = json.loads((SHIPPED / f"{kind}.json").read_text())
        assert manifest["weights_sha256"] == file_sha256(SHIPPED / f"{kind}.pt"), kind
        assert manifest["data"]["hash"] and manifest["code_version"] and "seed" in manifest["train"]
        assert manifest["step"] == manifest["train"]["steps"]  # a finished run, not an intermediate save
    assert json.loads((SHIPPED / "affordance.json").read_text())["data"]["episodes"] >= 100


def test_the_shipped_checkpoint_plans_in_process_and_behind_the_service(tmp_path):
    """`policy: learned` without params loads models/weights/, in this process and in `runtime serve
    affordance`: the same networks (the service draws its own samples, so the grasps differ; the
    disassembly direction, decoded at z = 0, only by the resampling of the clouds)."""
    from runtime.registry import make_policy
    from tests.models.learned_helpers import plan_behind_the_service

    obs = _observation()
    local = make_policy("learned", {})
    assert local.candidates == 12
    expected = local.plan(obs, ("left", "right"), np.random.default_rng(5))
    got = plan_behind_the_service(tmp_path, {}, obs, 5)
    assert got.source == expected.source == "learned"
    assert {a: g.part for a, g in got.grasps.items()} == {a: g.part for a, g in expected.grasps.items()}
    assert len(got.candidates["left"]) == len(expected.candidates["left"]) == 12
    assert np.degrees(np.arccos(np.clip(got.disassembly_dir @ expected.disassembly_dir, -1, 1))) < 10.0
