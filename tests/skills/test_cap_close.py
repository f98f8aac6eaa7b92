"""cap_close: the measurement geometry on synthetic clouds, the config's parameter errors, and the oracle
closing the cap on a fixed bottle in the real Drake sim (configs/cap_close.yaml)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from runtime.config import ConfigError, load_config
from runtime.episode import run_episode
from runtime.registry import resolve_skill
from models.planner import PlanningError
from skills.cap_close.grasps import bottle_grasps, neck_keepout
from skills.cap_close.params import CapCloseParams
from skills.cap_close.upright import Upright, bottle_from_cloud, cap_from_cloud, fit_circle, seating_error

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "configs" / "cap_close.yaml"


def _pose(rotvec_deg: tuple[float, float, float], xyz: tuple[float, float, float]) -> np.ndarray:
    X = np.eye(4)
    X[:3, :3] = Rotation.from_rotvec(np.radians(rotvec_deg)).as_matrix()
    X[:3, 3] = xyz
    return X


def _half_cylinder(radius: float, z0: float, z1: float, X: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Points on the camera-facing half (+x) of a cylinder's side, in the local frame then moved by X."""
    angle = rng.uniform(-np.pi / 2, np.pi / 2, 3000)
    z = rng.uniform(z0, z1, 3000)
    local = np.c_[radius * np.cos(angle), radius * np.sin(angle), z, np.ones(3000)]
    return (local @ X.T)[:, :3] + rng.normal(0.0, 3e-4, (3000, 3))


def test_circle_fit_on_a_partial_arc():
    angle = np.linspace(0.2, 2.2, 50)
    xy = np.c_[0.03 + 0.02 * np.cos(angle), -0.01 + 0.02 * np.sin(angle)]
    centre, radius = fit_circle(xy)
    assert np.allclose(centre, [0.03, -0.01], atol=1e-9) and radius == pytest.approx(0.02, abs=1e-9)


def test_bottle_axis_and_rim_from_a_half_seen_tilted_bottle():
    rng = np.random.default_rng(0)
    X = _pose((3.0, -2.0, 0.0), (0.05, -0.02, 0.0))
    body = _half_cylinder(0.03, 0.0, 0.12, X, rng)
    neck = _half_cylinder(0.013, 0.12, 0.18, X, rng)
    shape = bottle_from_cloud(np.vstack([body, neck]))
    tilt_error = np.degrees(np.arccos(shape.axis @ X[:3, 2]))
    assert tilt_error < 1.0, tilt_error
    true_rim = (X @ [0, 0, 0.18, 1.0])[:3]
    assert np.linalg.norm(shape.top[:2] - true_rim[:2]) < 1.5e-3
    body_rows = shape.profile[shape.profile[:, 0] < 0.1]
    assert np.allclose(body_rows[:, 1], 0.03, atol=1.5e-3)  # the radius of the visible half, not its spread


def test_cap_centre_and_top_from_its_top_face():
    rng = np.random.default_rng(1)
    r = 0.017 * np.sqrt(rng.random(500))
    a = rng.uniform(0, 2 * np.pi, 500)
    top = np.c_[0.01 + r * np.cos(a), 0.25 + r * np.sin(a), np.full(500, 0.019)]
    side = _half_cylinder(0.017, 0.0, 0.019, _pose((0, 0, 0), (0.01, 0.25, 0.0)), rng)
    shape = cap_from_cloud(np.vstack([top, side]), table_z=0.0)
    assert np.linalg.norm(shape.top[:2] - [0.01, 0.25]) < 1e-3
    assert shape.top[2] == pytest.approx(0.019, abs=1e-3)


def test_a_cap_seated_on_a_tilted_neck_is_measured_along_the_necks_axis():
    rng = np.random.default_rng(2)
    X = _pose((12, 0, 0), (0.0, 0.0, 0.2))  # the cap's frame: origin at the centre of its top face
    r = 0.017 * np.sqrt(rng.random(800))
    a = rng.uniform(0, 2 * np.pi, 800)
    face = np.c_[r * np.cos(a), r * np.sin(a), np.zeros(800), np.ones(800)] @ X.T
    side = _half_cylinder(0.017, -0.019, 0.0, X, rng)
    cloud = np.vstack([face[:, :3], side])
    along = cap_from_cloud(cloud, table_z=0.0, axis=X[:3, 2])
    assert np.linalg.norm(along.top - X[:3, 3]) < 1e-3
    vertical = cap_from_cloud(cloud, table_z=0.0)  # its highest points are one edge of the face
    assert np.linalg.norm(vertical.top[:2] - X[:2, 3]) > 3e-3


def test_a_short_bottle_is_grasped_between_the_palms_clearance_and_the_cap_hands_room():
    p = CapCloseParams()
    z = np.arange(0.010, 0.071, 0.006)  # slices 6 mm apart, as the camera's profile
    bottle = Upright(np.array([0.0, -0.25, 0.072]), np.array([0.0, 0.0, 1.0]), 0.0,
                     np.c_[z, np.where(z < 0.055, 0.024, 0.020)])  # straight up to its shoulder at 5.5 cm
    base = np.array([0.0, -0.6, 0.0])
    # a pill cap gripped at its top: the seated cap's fingertips reach 8.5 mm below the rim
    grasps = bottle_grasps(p, 0.0, base, bottle, neck_keepout(p, 0.0005))
    assert {round(X[2, 3], 4) for X in grasps} == {p.bottle_min_grasp_z_m}  # between two slices: the interval's end
    assert all(np.allclose(X[:2, 3], [0.0, -0.25]) for X in grasps)
    with pytest.raises(PlanningError, match="bottle_min_grasp_z_m"):  # gripped 8 mm deep: no room left
        bottle_grasps(p, 0.0, base, bottle, neck_keepout(p, 0.008))


def test_seating_error_ignores_the_turn_about_the_axis_and_sees_tilt_and_height():
    X_bottle = _pose((2.0, 1.0, 0.0), (0.0, 0.0, 0.08))
    turned = X_bottle @ _pose((0.0, 0.0, 70.0), (0.0, 0.0, 0.0))
    axial, radial, tilt = seating_error(X_bottle, turned, top_local_z=0.1)
    assert abs(axial) < 1e-12 and radial < 1e-12 and tilt < 1e-6
    high = X_bottle @ _pose((0.0, 0.0, 0.0), (0.0, 0.0, 0.014))  # resting on the rim instead of over the neck
    assert seating_error(X_bottle, high, 0.1)[0] == pytest.approx(0.014)
    tilted = X_bottle @ _pose((8.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert seating_error(X_bottle, tilted, 0.1)[2] == pytest.approx(8.0)


def test_the_config_validates_and_names_its_implementations():
    cfg = load_config(CONFIG)
    state = cfg.task.states[cfg.task.initial]
    assert state.skill == "cap_close"
    assert cfg.scene.object.variant == "bottle_cap"
    for impl in ("heuristic", "oracle"):
        assert resolve_skill("cap_close", impl).impl == impl


@pytest.mark.parametrize("override, field, words", [
    ("task.states.close.params.insert_speed_mps=0.5", "task.states.close.params.insert_speed_mps", "less than or equal"),
    ("task.states.close.params.meet_xy=[0.0, 0.0, 0.1]", "task.states.close.params.meet_xy", "at most 2"),
    ("task.states.close.params.aproach_m=0.02", "task.states.close.params.aproach_m", "approach_m"),
])
def test_a_bad_parameter_is_an_error_naming_the_field(override, field, words):
    with pytest.raises(ConfigError) as err:
        load_config(CONFIG, [override])
    issue = err.value.issues[0]
    assert issue.path == field and issue.file == str(CONFIG)
    assert words in issue.message, issue.message


def test_a_bad_parameter_in_the_file_names_its_line(tmp_path):
    text = CONFIG.read_text()
    old = "approach_m: 0.025}"
    assert old in text
    path = tmp_path / "cap.yaml"
    path.write_text(text.replace(old, "approach_m: -0.01}"))
    with pytest.raises(ConfigError) as err:
        load_config(path)
    issue = err.value.issues[0]
    assert issue.path == "task.states.close.params.approach_m"
    assert issue.line == next(n for n, line in enumerate(path.read_text().splitlines(), 1) if "approach_m" in line)


@pytest.mark.parametrize("episode", [
    [],
    # a tall bottle (24 cm) held low: carried by a joint move its foot struck the table and it turned 16 deg
    # in the hand, past what the cap arm could follow down the neck
    ["seed=0", "scene.placement_seed=0", "scene.object.category=BeerBottle", "scene.object.instance=2"],
], ids=["Bottle-0", "BeerBottle-2"])
def test_the_oracle_seats_the_cap_on_the_bottle(tmp_path, episode):
    cfg = load_config(CONFIG, ["recording.enabled=false", "task.states.close.impl=oracle",
                               "task.states.close.retries=0", *episode])
    v = run_episode(cfg, tmp_path).verdict
    assert v.status == "succeeded", (v.reason, v.transitions)
    assert "capped" in v.reason
    # both pieces share the unbroken object's frame: seated == identical poses (the oracle matches the turn too)
    assert v.delta_p_m < 0.003, v.delta_p_m
    assert v.delta_q_deg < 3.0, v.delta_q_deg
    assert v.success_strict and not v.bad_contacts
