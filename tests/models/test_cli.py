import json

from models.cli import main


def test_train_affordance_from_the_command_line(tmp_path, capsys):
    assert main(["make-synthetic-episodes", "--out", str(tmp_path / "ep"), "--n", "12"]) == 0
    capsys.readouterr()
    assert main(["train", "affordance", "--data", str(tmp_path / "ep"), "--out", str(tmp_path / "ck"),
                 "--steps", "2", "--batch-size", "2", "--val-every", "1", "--checkpoint-every", "1",
                 "--threads", "1"]) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert out["step"] == 2 and "critic2_accuracy" in out["metrics"]
    assert (tmp_path / "ck" / "affordance.json").exists() and (tmp_path / "ck" / "affordance_losses.png").exists()
    # resume to more steps continues from the checkpoint
    assert main(["train", "affordance", "--data", str(tmp_path / "ep"), "--out", str(tmp_path / "ck"),
                 "--steps", "3", "--batch-size", "2", "--threads", "1", "--resume"]) == 0
    manifest = json.loads((tmp_path / "ck" / "affordance.json").read_text())
    assert manifest["step"] == 3
