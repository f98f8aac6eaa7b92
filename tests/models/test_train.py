import json

import pytest
import rerun as rr
import torch

from models.data.synthetic import synthetic_cut_box_pairs
from models.presets import tiny_shape_config
from models.train import TrainConfig
from models.training_jobs import shape_trainer


def _trainer(out, steps, seed=0, pairs=None):
    config = TrainConfig(steps=steps, batch_size=2, val_every=2, checkpoint_every=2, seed=seed, threads=1)
    return shape_trainer(pairs or synthetic_cut_box_pairs(5), out, config, tiny_shape_config())


def _weights(out):
    return torch.load(out / "shape_model.pt", weights_only=False)["model"]


def test_resumed_training_equals_an_uninterrupted_run(tmp_path):
    _trainer(tmp_path / "full", 4).run(progress=False)
    _trainer(tmp_path / "split", 2).run(progress=False)
    _trainer(tmp_path / "split", 4).run(resume=True, progress=False)
    a, b = _weights(tmp_path / "full"), _weights(tmp_path / "split")
    assert all(torch.equal(a[k], b[k]) for k in a)
    _trainer(tmp_path / "other", 4, seed=1).run(progress=False)
    c = _weights(tmp_path / "other")
    assert not all(torch.equal(a[k], c[k]) for k in a)


def test_manifest_curves_and_recording(tmp_path):
    result = _trainer(tmp_path, 4).run(progress=False)
    manifest = json.loads((tmp_path / "shape_model.json").read_text())
    assert manifest["format"] == "biassemble.checkpoint" and manifest["format_version"] == 1
    assert manifest["architecture"] == "biassemble.shape_model"
    assert manifest["config"]["disassembly"]["points_per_part"] == 128
    assert manifest["data"]["hash"] and manifest["code_version"]
    assert set(manifest["metrics"]) == {"feasible_fraction", "axis_err_deg", "axis_err_deg_median", "rot_err_deg",
                                        "trans_err_m"}
    assert manifest["step"] == 4 and len(result["history"]) == 4
    assert (tmp_path / "shape_model_losses.png").stat().st_size > 1000
    chunks = rr.chunk.RrdReader(str(tmp_path / "shape_model_losses.rrd")).stream().to_chunks()
    paths = {str(c.entity_path) for c in chunks}
    assert "/train/loss/total" in paths and "/val/feasible_fraction" in paths


def test_resume_on_other_data_is_refused(tmp_path):
    _trainer(tmp_path, 2).run(progress=False)
    with pytest.raises(ValueError, match="trained on data"):
        _trainer(tmp_path, 4, pairs=synthetic_cut_box_pairs(5, seed=9)).run(resume=True, progress=False)
