from __future__ import annotations

import numpy as np
import pytest
from pydantic import ValidationError

from models.planner import PlanningError
from perception.observation import Observation, PartCloud
from skills.policies.heuristic import HeuristicParams, HeuristicPolicy, finger_fit, seam_normal

ARMS = ("left", "right")


def ball_cap(centre, n=600, seed=0, below=-0.3) -> PartCloud:
    """Points on a 4 cm ball down to normal z = `below` (what a camera above sees of a lying part)."""
    rng = np.random.default_rng(seed)
    normals = rng.normal(size=(4 * n, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    normals = normals[normals[:, 2] > below][:n]
    return PartCloud(points=0.04 * normals + centre, normals=normals)


def observation(imaginary: bool, separation=(0.0, 0.0, 1.0)) -> Observation:
    parts = {"piece_0": ball_cap([0.5, -0.15, 0.04], seed=1), "piece_1": ball_cap([0.5, 0.15, 0.04], seed=2)}
    shape = {}
    if imaginary:  # the assembled object: two halves of a ball, split across `separation`
        d = np.asarray(separation, float) / np.linalg.norm(separation)
        pts = np.random.default_rng(5).normal(size=(2000, 3))
        pts = 0.05 * pts / np.linalg.norm(pts, axis=1, keepdims=True)
        shape = {"piece_0": pts[pts @ d < 0], "piece_1": pts[pts @ d >= 0]}
    return Observation(parts=parts, scene=np.concatenate([p.points for p in parts.values()]), time=0.0,
                       imaginary=shape)


PAPER_SAMPLER = HeuristicParams(fit_fingers=False, n_candidates=6)  # the paper's candidates, unfiltered


def test_grasps_follow_the_heuristic():
    policy = HeuristicPolicy(PAPER_SAMPLER)
    obs = observation(imaginary=True)
    for seed in range(30):
        plan = policy.plan(obs, ARMS, np.random.default_rng(seed))
        assert plan.source == "heuristic"
        for arm, part in zip(ARMS, ("piece_0", "piece_1")):
            grasp = plan.grasps[arm]
            assert grasp.part == part
            rotation = grasp.X_WG[:3, :3]
            np.testing.assert_allclose(rotation.T @ rotation, np.eye(3), atol=1e-9)
            assert np.linalg.det(rotation) == pytest.approx(1.0)
            assert grasp.approach[2] <= 1e-12, "approached from below"
            cloud = obs.parts[part]
            index = np.flatnonzero(np.all(cloud.points == grasp.contact_point, axis=1))
            assert len(index) == 1, "the contact is an observed point"
            inward = -cloud.normals[index[0]]
            tilt = np.degrees(np.arccos(np.clip(inward @ grasp.approach, -1, 1)))
            assert tilt <= 33.0 + 1e-9
            np.testing.assert_allclose(grasp.X_WG[:3, 3], grasp.contact_point + 0.01 * grasp.approach)
            # 6 candidates: the same approach, x-axis turned by 60 deg steps.
            options = plan.candidates[arm]
            assert len(options) == 6 and options[0] is grasp
            for k, option in enumerate(options):
                np.testing.assert_allclose(option.approach, grasp.approach, atol=1e-12)
                cos = np.clip(option.x_axis @ grasp.x_axis, -1, 1)
                assert np.degrees(np.arccos(cos)) == pytest.approx(min(60 * k, 360 - 60 * k), abs=1e-4)


def test_tilts_are_spread_like_min_30_abs_normal_25():
    policy = HeuristicPolicy(PAPER_SAMPLER)
    obs = observation(imaginary=False)
    tilts = []
    for seed in range(300):
        grasp = policy.plan(obs, ARMS, np.random.default_rng(seed)).grasps["left"]
        cloud = obs.parts["piece_0"]
        inward = -cloud.normals[np.flatnonzero(np.all(cloud.points == grasp.contact_point, axis=1))[0]]
        tilts.append(np.degrees(np.arccos(np.clip(inward @ grasp.approach, -1, 1))))
    tilts = np.array(tilts)
    assert tilts.max() <= 33.0 + 1e-9 and np.median(tilts) == pytest.approx(17, abs=4)


def test_same_rng_same_plan_and_different_rng_different_plan():
    policy, obs = HeuristicPolicy(), observation(imaginary=True)
    a, b = (policy.plan(obs, ARMS, np.random.default_rng(7)) for _ in range(2))
    np.testing.assert_array_equal(a.grasps["left"].X_WG, b.grasps["left"].X_WG)
    np.testing.assert_array_equal(a.alignment, b.alignment)
    c = policy.plan(obs, ARMS, np.random.default_rng(8))
    assert not np.allclose(a.grasps["left"].X_WG, c.grasps["left"].X_WG)


@pytest.mark.parametrize("separation", [(1.0, 0.2, 0.1), (0.3, -1.0, 0.2), (0.0, 0.0, 1.0)])
def test_alignment_turns_the_separation_onto_the_line_between_the_robots(separation):
    policy, obs = HeuristicPolicy(), observation(imaginary=True, separation=separation)
    for seed in range(10):  # the alignment alone (plan() adds the grasps, which ball caps do not afford)
        disassembly_dir, M = policy.alignment(obs, ("piece_0", "piece_1"), np.random.default_rng(seed))
        np.testing.assert_allclose(M[:3, :3].T @ M[:3, :3], np.eye(3), atol=1e-9)
        # Part 2 (right arm's) lies at +y of part 1 on the table, so it must end up on the +y side.
        assert disassembly_dir[1] > 0.8
        moved = {n: (M[:3, :3] @ pts.T).T + M[:3, 3] for n, pts in obs.imaginary.items()}
        centre = np.concatenate(list(moved.values())).mean(axis=0)
        midpoint = (obs.parts["piece_0"].points.mean(axis=0) + obs.parts["piece_1"].points.mean(axis=0)) / 2
        np.testing.assert_allclose(centre, midpoint + [0, 0, 0.3], atol=1e-9)  # lifted lift_m above the parts
        direction = moved["piece_1"].mean(axis=0) - moved["piece_0"].mean(axis=0)
        np.testing.assert_allclose(direction / np.linalg.norm(direction), disassembly_dir, atol=1e-9)


def test_without_an_imaginary_shape_the_direction_comes_from_the_observed_parts():
    plan = HeuristicPolicy().plan(observation(imaginary=False), ARMS, np.random.default_rng(0))
    assert plan.disassembly_dir[1] > 0.8
    assert set(plan.affordance) == {"piece_0", "piece_1"}
    assert plan.affordance["piece_0"].shape == (600,) and 0 < plan.affordance["piece_0"].mean() < 1


def test_no_plan_when_nothing_can_be_grasped_from_above_or_one_part_is_missing():
    underside = ball_cap([0.5, 0.0, 0.1], below=-1.0)
    bottom = PartCloud(points=underside.points[underside.normals[:, 2] < -0.9],
                       normals=underside.normals[underside.normals[:, 2] < -0.9])
    obs = Observation(parts={"piece_0": bottom, "piece_1": ball_cap([0.5, 0.2, 0.04])}, scene=np.zeros((0, 3)),
                      time=0.0)
    with pytest.raises(PlanningError, match="piece_0.*approaching from below"):
        HeuristicPolicy().plan(obs, ARMS, np.random.default_rng(0))
    with pytest.raises(PlanningError, match="need two observed parts"):
        HeuristicPolicy().plan(Observation(parts={"piece_1": bottom}, scene=np.zeros((0, 3)), time=0.0), ARMS,
                               np.random.default_rng(0))


def test_params_are_validated():
    with pytest.raises(ValidationError, match="approach_max_deg"):
        HeuristicParams(approach_max_deg=120)
    with pytest.raises(ValidationError, match="lift"):
        HeuristicParams.model_validate({"lift": 0.3})
    assert HeuristicPolicy(HeuristicParams(n_candidates=3, fit_fingers=False)).plan(
        observation(True), ARMS, np.random.default_rng(0)).candidates["left"].__len__() == 3


def open_cup(centre, radius=0.05, height=0.10, wall=0.004, n=3000, seed=0) -> PartCloud:
    """What a camera above sees of an upright thin-walled cup: the outer wall, the rim and the inner wall."""
    rng = np.random.default_rng(seed)
    a, h = rng.uniform(0, 2 * np.pi, n), rng.uniform(0, height, n)
    kind = rng.integers(0, 3, n)  # 0 outer, 1 inner, 2 rim
    r = np.where(kind == 0, radius, np.where(kind == 1, radius - wall, radius - wall * rng.random(n)))
    z = np.where(kind == 2, height, h)
    radial = np.column_stack([np.cos(a), np.sin(a), np.zeros(n)])
    normals = np.where((kind == 2)[:, None], [0.0, 0.0, 1.0], np.where((kind == 0)[:, None], radial, -radial))
    return PartCloud(points=np.column_stack([r * np.cos(a), r * np.sin(a), z]) + centre, normals=normals)


def test_fitting_grasps_pinch_a_thin_wall_at_its_rim_each_at_a_new_point():
    cups = {"piece_0": open_cup([0.5, -0.15, 0.0], seed=1), "piece_1": open_cup([0.5, 0.15, 0.0], seed=2)}
    obs = Observation(parts=cups, scene=np.zeros((0, 3)), time=0.0)
    plan = HeuristicPolicy().plan(obs, ARMS, np.random.default_rng(0))
    for arm, part in zip(ARMS, cups):
        options = plan.candidates[arm]
        assert len(options) == 12
        contacts = np.array([g.contact_point for g in options])
        assert np.min(np.linalg.norm(contacts[:, None] - contacts[None], axis=2) + np.eye(12)) > 0.01, "new points"
        for g in options:
            assert g.contact_point[2] > 0.085, "a face-on grasp of the wall cannot close on it"
            G = (cups[part].points - g.X_WG[:3, 3]) @ g.X_WG[:3, :3]
            between = G[(np.abs(G[:, 0]) <= 0.01) & (np.abs(G[:, 2]) <= 0.012) & (np.abs(G[:, 1]) < 0.04)]
            assert len(between) >= 3 and np.ptp(between[:, 1]) < 0.03, "the fingers straddle the wall"


def test_finger_fit_rejects_a_wide_face_and_fingertips_below_the_floor():
    cup = open_cup([0.0, 0.0, 0.0])
    face_on = np.eye(4)
    face_on[:3, :3] = np.column_stack([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # approach -x
    face_on[:3, 3] = [0.05 - 0.01, 0.0, 0.05]
    assert finger_fit(face_on, cup.points, cup.points, 0.0) is None
    rim = np.eye(4)
    rim[:3, :3] = np.column_stack([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])  # top-down, fingers radial
    rim[:3, 3] = [0.048, 0.0, 0.09]
    assert finger_fit(rim, cup.points, cup.points, 0.0) is not None
    assert finger_fit(rim, cup.points, cup.points, 0.085) is None


def bar_on_legs(centre, radius=0.0015, n=3000, seed=7) -> PartCloud:
    """A 3 mm rod 5 cm above the table on two legs: whatever pinches it presses it along one line."""
    rng = np.random.default_rng(seed)
    a = rng.uniform(0, 2 * np.pi, n)
    normals = np.column_stack([np.zeros(n), np.cos(a), np.sin(a)])
    bar = np.column_stack([rng.uniform(-0.06, 0.06, n), np.zeros(n), np.full(n, 0.05)]) + radius * normals
    legs = np.column_stack([rng.choice([-0.08, 0.08], 400), np.zeros(400), rng.uniform(0.0, 0.05, 400)])
    leg_normals = np.column_stack([np.sign(legs[:, 0]), np.zeros(400), np.zeros(400)])
    return PartCloud(points=np.concatenate([bar, legs]) + centre, normals=np.concatenate([normals, leg_normals]))


def test_where_nothing_holds_without_pivoting_the_candidates_still_straddle_material():
    from skills.policies.heuristic import finger_fits
    bar = bar_on_legs(np.array([0.5, -0.15, 0.0]))
    policy = HeuristicPolicy(HeuristicParams(n_candidates=6))
    options = policy.grasp_candidates("piece_0", bar, np.random.default_rng(0))
    contacts = np.array([g.contact_point for g in options])
    assert len(options) >= 2 and np.ptp(contacts, axis=0).max() > 0.01, "new points, not the turns at one"
    for g in options:
        assert finger_fit(g.X_WG, bar.points, bar.points, 0.0) is None, "a rod pinched along one line pivots"
        assert finger_fits(g.X_WG[None, None], bar.points, lambda: bar.points, 0.0, steady=False)[0] is not None
        G = (bar.points - g.X_WG[:3, 3]) @ g.X_WG[:3, :3]
        between = G[(np.abs(G[:, 0]) <= 0.01) & (np.abs(G[:, 2]) <= 0.012) & (np.abs(G[:, 1]) < 0.04)]
        assert len(between) >= 3 and np.ptp(between[:, 1]) < 0.03, "the fingers straddle the rod"


def _lip(centre, z, r_in=0.062, r_out=0.085, n=1500, seed=3) -> np.ndarray:
    """A flat ring standing off a cup's outer wall at height z, where a finger outside the wall comes
    down: material the camera above does not see in this test (as it misses a piece's underside)."""
    rng = np.random.default_rng(seed)
    a, r = rng.uniform(0, 2 * np.pi, n), rng.uniform(r_in, r_out, n)
    return np.column_stack([r * np.cos(a), r * np.sin(a), np.full(n, z)]) + centre


def test_registered_parts_are_checked_complete_so_the_fingers_avoid_what_the_camera_missed():
    centres = {"piece_0": np.array([0.5, -0.15, 0.0]), "piece_1": np.array([0.5, 0.15, 0.0])}
    seen = {name: open_cup(c, seed=k) for k, (name, c) in enumerate(centres.items())}
    complete = {name: np.concatenate([seen[name].points, _lip(c, 0.095)]) for name, c in centres.items()}
    everything = np.concatenate(list(complete.values()))

    def misfits(plan) -> int:
        """Candidates whose fingers do not fit the complete cups (the lip under a finger)."""
        return sum(finger_fit(g.X_WG, complete[name], everything, 0.0) is None
                   for arm, name in zip(ARMS, seen) for g in plan.candidates[arm])

    blind = Observation(parts=seen, scene=np.zeros((0, 3)), time=0.0)
    registered = Observation(parts=seen, scene=np.zeros((0, 3)), time=0.0, imaginary=complete,
                             poses={name: np.eye(4) for name in seen})
    assert misfits(HeuristicPolicy().plan(blind, ARMS, np.random.default_rng(0))) > 0
    plan = HeuristicPolicy().plan(registered, ARMS, np.random.default_rng(0))
    assert all(len(plan.candidates[arm]) >= 6 for arm in ARMS)  # of 12: the palm rules out the deepest rim grasps
    assert misfits(plan) == 0


def test_with_a_registered_part_the_grasps_that_keep_clear_and_have_the_shortest_lever_come_first():
    from skills.policies.heuristic import _lever
    centres = {"piece_0": np.array([0.5, -0.15, 0.0]), "piece_1": np.array([0.5, 0.15, 0.0])}
    seen = {name: open_cup(c, seed=k) for k, (name, c) in enumerate(centres.items())}
    registered = Observation(parts=seen, scene=np.zeros((0, 3)), time=0.0,
                             imaginary={name: cloud.points for name, cloud in seen.items()},
                             poses={name: np.eye(4) for name in seen})
    plan = HeuristicPolicy().plan(registered, ARMS, np.random.default_rng(0))
    blind = HeuristicPolicy().plan(Observation(parts=seen, scene=np.zeros((0, 3)), time=0.0), ARMS,
                                   np.random.default_rng(0))
    facts = HeuristicPolicy._registered(registered, tuple(seen), plan.disassembly_dir, plan.alignment)
    for arm, name in zip(ARMS, seen):
        centre = seen[name].points.mean(axis=0)
        keys = [(not facts[name].clears(g.X_WG), not facts[name].own_side(g.X_WG), _lever(g.X_WG, centre))
                for g in plan.candidates[arm]]
        assert keys == sorted(keys)  # clearing the other piece first, the hand on its side of the seam, then by lever
        levers = [k[2] for k in keys]
        assert min(levers) < np.median([_lever(g.X_WG, centre) for g in blind.candidates[arm]])


def test_the_turns_are_rodrigues_turns_of_the_x_axis_exactly():
    from skills.geometry import rotation_about
    from skills.policies.heuristic import _turn_rotations
    rng = np.random.default_rng(4)
    for _ in range(50):
        approach = rng.normal(size=3)
        approach /= np.linalg.norm(approach)
        x_axis = np.cross(approach, rng.normal(size=3))
        x_axis /= np.linalg.norm(x_axis)
        for k, rotation in enumerate(_turn_rotations(approach, x_axis, 6, 60.0)):
            x_k = rotation_about(approach, np.radians(k * 60.0)) @ x_axis
            np.testing.assert_array_equal(rotation, np.column_stack([x_k, np.cross(approach, x_k), approach]))


def test_finger_fits_of_turns_at_depths_are_each_grasps_finger_fit_exactly():
    from skills.policies.heuristic import _turn_rotations, finger_fits
    cup = open_cup([0.0, 0.0, 0.0])
    rng = np.random.default_rng(6)
    checked = 0
    for index in rng.choice(len(cup.points), 40, replace=False):
        approach = -cup.normals[index]
        x_axis = np.cross(approach, rng.normal(size=3))
        rotations = _turn_rotations(approach, x_axis / np.linalg.norm(x_axis), 6, 60.0)
        poses = np.zeros((3, 6, 4, 4))
        poses[..., :3, :3] = rotations
        poses[..., :3, 3] = (cup.points[index] + np.array([0.01, 0.016, 0.022])[:, None] * approach)[:, None]
        poses[..., 3, 3] = 1.0
        batch = finger_fits(poses, cup.points, lambda: cup.points, 0.0)
        alone = [finger_fit(X, cup.points, cup.points, 0.0) for X in poses.reshape(-1, 4, 4)]
        assert batch == alone == [_plain_finger_fit(X, cup.points, cup.points, 0.0) for X in poses.reshape(-1, 4, 4)]
        checked += sum(s is not None for s in alone)
    assert checked > 0, "some grasps fit"


def _plain_finger_fit(X_WG, part, obstacles, floor_z):
    """finger_fit as one grasp's straightforward checks on every point: what the batched one must equal."""
    from skills.hand import FINGER_LEN, FINGER_THICK, PALM_DEPTH, PALM_HALF_X, PALM_HALF_Y, holds_without_pivot, \
        pregrasp_width
    R, t = X_WG[:3, :3], X_WG[:3, 3]
    own = (part - t) @ R
    pads = (np.abs(own[:, 0]) <= 0.01) & (np.abs(own[:, 2]) <= 0.012) & (np.abs(own[:, 1]) < 0.068 / 2 + 0.006)
    if pads.sum() < 3:
        return None
    lo, hi = own[pads, 1].min(), own[pads, 1].max()
    if hi - lo > 0.068 or not holds_without_pivot(own[pads]):
        return None
    open_half = pregrasp_width(own[pads]) / 2
    p = (obstacles - t) @ R
    x, y, z = np.abs(p[:, 0]), np.abs(p[:, 1]), p[:, 2]
    column = (x <= 0.01 + 0.003) & (z <= 0.012) & (y >= open_half - 0.003) & (y <= open_half + FINGER_THICK)
    palm = (z < -FINGER_LEN) & (z >= -FINGER_LEN - PALM_DEPTH) & (x <= PALM_HALF_X) & (y <= PALM_HALF_Y)
    if np.any(column | palm):
        return None
    tips = np.array([[sx * 0.01, sy * (open_half + FINGER_THICK), 0.012] for sx in (-1, 1) for sy in (-1, 1)])
    if (tips @ R.T + t)[:, 2].min() < floor_z + 0.004:
        return None
    return -(hi - lo + abs(hi + lo) / 2) / 0.068


def _box_surface(lo, hi, n=3000, seed=0) -> np.ndarray:
    """Points on the faces of the box [lo, hi] (each face as likely as its area)."""
    rng = np.random.default_rng(seed)
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    p = rng.uniform(lo, hi, (n, 3))
    axis, side = rng.integers(0, 3, n), rng.integers(0, 2, n)
    p[np.arange(n), axis] = np.where(side == 1, hi[axis], lo[axis])
    return p


def test_the_seam_direction_is_the_normal_of_where_the_parts_meet_not_the_line_between_their_centroids():
    first = _box_surface([-0.05, 0.0, 0.0], [0.0, 0.1, 0.05], seed=1)  # they meet on x = 0, offset along y
    second = _box_surface([0.0, 0.05, 0.0], [0.05, 0.15, 0.05], seed=2)
    centroids = second.mean(axis=0) - first.mean(axis=0)
    unit = centroids / np.linalg.norm(centroids)
    assert unit @ [1.0, 0.0, 0.0] < 0.75, "the centroids' line is 45 deg off the seam's normal"
    normal = seam_normal(first, second, unit, 0.008)
    assert normal @ [1.0, 0.0, 0.0] > np.cos(np.radians(3.0))
    assert np.array_equal(seam_normal(first, second + [0.5, 0, 0], unit, 0.008), unit), "apart: no seam to fit"
    obs = Observation(parts={"piece_0": PartCloud(first, np.zeros_like(first)),
                             "piece_1": PartCloud(second, np.zeros_like(second))},
                      scene=np.zeros((0, 3)), time=0.0, imaginary={"piece_0": first, "piece_1": second})
    for params, expected in ((HeuristicParams(direction="seam"), [1.0, 0.0, 0.0]), (HeuristicParams(), unit)):
        d, M = HeuristicPolicy(params).alignment(obs, ("piece_0", "piece_1"), np.random.default_rng(0))
        assert (M[:3, :3].T @ d) @ expected > np.cos(np.radians(3.0)), "the direction, in the imaginary frame"
