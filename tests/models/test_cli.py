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


def test_build_pairs_takes_its_instances_from_the_named_split(tmp_path, capsys):
    from models.data.pairs import PairSet
    from objects.split import instances_in_split, split_of

    out = tmp_path / "novel.npz"
    assert main(["build-pairs", "--out", str(out), "--split", "novel_instances", "--categories", "Mug",
                 "--instances", "1", "--points", "128", "--dirs", "40"]) == 0
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1])["split"] == "novel_instances"
    (name,) = PairSet.load(out).names
    category, instance, _ = name.split("/")
    assert int(instance) == instances_in_split("Mug", "novel_instances", 1)[0]
    assert split_of(category, int(instance)) == "novel_instances"
