"""The disassembly predictor, trained briefly on fractured objects from the objects package, beats a
random-direction baseline on held-out pairs (the fraction of predicted directions that are feasible)."""
from objects import ObjectSpec

from models.data.pairs import SceneSettings, build_pairs_from_objects
from models.presets import tiny_shape_config
from models.train import TrainConfig
from models.training_jobs import evaluate_shape_model, shape_trainer, split_pairs

SPECS = [ObjectSpec(category=c, instance=i, seed=0) for c in ("Mug", "Bowl", "Vase", "Bottle", "Teapot") for i in (0, 1)]


def test_trained_disassembly_predictor_beats_random_directions(tmp_path):
    pairs = build_pairs_from_objects(SPECS, points_per_piece=1024, n_dirs=300)
    config = TrainConfig(steps=200, batch_size=8, val_every=200, checkpoint_every=200, seed=0, threads=1, lr_step=100)
    trainer = shape_trainer(pairs, tmp_path, config, tiny_shape_config(), val_fraction=0.3)
    trainer.run(progress=False)
    _, held_out = split_pairs(pairs, 0.3, config.seed)
    assert set(held_out.names).isdisjoint(trainer.data["train"])
    scene = SceneSettings(points_per_part=128, scene_points=256)
    learned = evaluate_shape_model(trainer.model, held_out, scene, rotations=6)["feasible_fraction"]
    random_baseline = float(held_out.feasible.mean())  # uniform directions: the feasible fraction
    print({"learned": learned, "random": random_baseline})
    assert learned > random_baseline + 0.15, (learned, random_baseline)


def test_a_learning_curve_point_trains_on_fewer_episodes_and_validates_on_the_same_ones(tmp_path):
    from dataclasses import replace

    import numpy as np

    from models.data.affordance_data import AffordanceDataSettings
    from models.data.episodes import EpisodeStore
    from models.data.synthetic import synthetic_cut_box_pairs, synthetic_episode
    from models.presets import tiny_affordance_config
    from models.training_jobs import affordance_trainer

    pairs = synthetic_cut_box_pairs(4)
    store = EpisodeStore(tmp_path / "episodes")
    rng = np.random.default_rng(0)
    for i in range(10):
        record = synthetic_episode(rng, pairs, i % 4)
        store.append(replace(record, meta={**record.meta, "seed": i}))
    config = TrainConfig(steps=1, batch_size=2, val_every=1, checkpoint_every=1, threads=1)
    settings = AffordanceDataSettings(scene_points=256, target_points=256)
    full = affordance_trainer(store, tmp_path / "a", config, tiny_affordance_config(), settings)
    part = affordance_trainer(store, tmp_path / "b", config, tiny_affordance_config(), settings, train_limit=3)
    assert (full.data["train"], part.data["train"]) == (8, 3)
    assert part.data["val_seeds"] == full.data["val_seeds"] and len(full.data["val_seeds"]) == 2
