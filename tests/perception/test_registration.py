"""Registration (perception/registration.py): a partial view of a shell-shaped piece
registers back onto its model within millimetres, from random starts, when normals are used; a piece
lying on its side is not registered turned over; the search is deterministic; the batched ICP does what
one ICP per start does; its point-to-plane steps (the search's ranking passes) settle in a few iterations
where point-to-point ones crawl."""
import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from perception.registration import Model, Plausibility, half_turns, icp, icp_batch, register, register_near
from skills.geometry import pose_error, sample_surface


def _mug_shard() -> trimesh.Trimesh:
    ring = trimesh.creation.annulus(r_min=0.036, r_max=0.04, height=0.09, sections=48)
    cut = trimesh.creation.box(extents=[0.1, 0.2, 0.2], transform=trimesh.transformations.translation_matrix([-0.05, 0, 0]))
    # a slanted top (as a fracture leaves it) so that no rotation maps the piece onto itself
    slant = trimesh.creation.box(extents=[0.3, 0.3, 0.1])
    slant.apply_transform(trimesh.transformations.rotation_matrix(np.radians(25), [0, 1, 0]))
    slant.apply_translation([0, 0, 0.075])
    return trimesh.boolean.difference([ring, cut, slant], engine="manifold")


def _seen_from(mesh: trimesh.Trimesh, X_WP: np.ndarray, camera: np.ndarray, rng) -> tuple[np.ndarray, np.ndarray]:
    """The surface points (world) a camera at `camera` sees of the piece at X_WP, normals towards it:
    front-facing and the first surface along the camera ray."""
    points, normals = sample_surface(mesh, 6000, rng)  # model frame
    eye = np.linalg.inv(X_WP)[:3, :3] @ camera + np.linalg.inv(X_WP)[:3, 3]
    facing = np.einsum("ij,ij->i", normals, eye - points) > 0
    points, normals = points[facing], normals[facing]
    hit, ray, _ = mesh.ray.intersects_location(np.repeat([eye], len(points), axis=0), points - eye,
                                               multiple_hits=False)
    first = np.zeros(len(points), dtype=bool)
    first[ray] = np.linalg.norm(hit - points[ray], axis=1) < 1e-4
    points, normals = points[first], normals[first]
    return points @ X_WP[:3, :3].T + X_WP[:3, 3], normals @ X_WP[:3, :3].T


def _tilted_shard_seen(rng) -> tuple[trimesh.Trimesh, np.ndarray, np.ndarray, np.ndarray]:
    """The mug shard turned and lifted above the table, and what the overhead camera sees of it
    (mesh, X_WP, points, normals)."""
    mesh = _mug_shard()
    X_WP = np.eye(4)
    X_WP[:3, :3] = Rotation.from_euler("xyz", [10, -20, 130], degrees=True).as_matrix()
    X_WP[:3, 3] = [0.1, -0.2, 0.05]
    seen, seen_normals = _seen_from(mesh, X_WP, np.array([0.55, 0.0, 0.75]), rng)
    return mesh, X_WP, seen, seen_normals


def test_a_partial_view_of_a_shell_registers_within_millimetres():
    rng = np.random.default_rng(0)
    mesh, X_WP, seen, seen_normals = _tilted_shard_seen(rng)
    assert len(seen) > 500
    model_points, model_normals = sample_surface(mesh, 2048, rng)
    X, rms = register(seen[::4], Model(model_points, model_normals), starts=64, seed=0,
                      observed_normals=seen_normals[::4])
    dp, dq = pose_error(X, X_WP)
    assert rms < 0.002
    assert dp < 0.004 and dq < 4.0, (dp, dq)
    # refined from a guess a few millimetres / degrees off, it comes back too
    guess = X_WP.copy()
    guess[:3, :3] = Rotation.from_euler("z", 8, degrees=True).as_matrix() @ guess[:3, :3]
    guess[:3, 3] += [0.005, -0.004, 0.003]
    X, _ = register(seen, Model(model_points, model_normals), guess, observed_normals=seen_normals)
    dp, dq = pose_error(X, X_WP)
    assert dp < 0.003 and dq < 3.0, (dp, dq)


def test_plausibility_prefers_the_pose_that_lies_on_the_table_and_explains_the_view():
    rng = np.random.default_rng(1)
    mesh = _mug_shard()
    X_WP = np.eye(4)
    X_WP[:3, :3] = Rotation.from_euler("x", 90, degrees=True).as_matrix()  # lying on its side
    X_WP[:3, 3] = [0.1, -0.2, -mesh.bounds[0, 1] + 0.001]  # lowest point just above the table
    camera = np.array([0.55, 0.0, 0.75])
    seen, _ = _seen_from(mesh, X_WP, camera, rng)
    model_points, model_normals = sample_surface(mesh, 2048, rng)
    model = Model(model_points, model_normals)
    check = Plausibility(seen, floor_z=0.0, viewpoint=camera)
    flipped = X_WP.copy()  # turned over about its own centre: half of it below the table, its inside up
    centre = X_WP[:3, :3] @ mesh.centroid + X_WP[:3, 3]
    turn = Rotation.from_euler("y", 180, degrees=True).as_matrix()
    flipped[:3, :3] = turn @ X_WP[:3, :3]
    flipped[:3, 3] = centre - turn @ (centre - X_WP[:3, 3]) - np.array([0.0, 0.0, 0.02])
    assert check.penalty(X_WP, model) < 0.004  # what the shell hides of its own front counts a little
    assert check.penalty(flipped, model) > check.penalty(X_WP, model) + 0.005


def test_a_piece_that_slipped_tens_of_degrees_in_the_hand_is_found_near_the_carried_pose():
    rng = np.random.default_rng(2)
    mesh = _mug_shard()
    X_WP = np.eye(4)
    X_WP[:3, :3] = Rotation.from_euler("xyz", [70, 10, 40], degrees=True).as_matrix()
    X_WP[:3, 3] = [0.0, 0.05, 0.35]  # held up in the air
    seen, seen_normals = _seen_from(mesh, X_WP, np.array([0.55, 0.0, 0.75]), rng)
    model = Model(*sample_surface(mesh, 2048, rng))
    slipped = X_WP.copy()  # where the grasp says it is: 70 deg off about the finger line, through the TCP
    tcp = X_WP[:3, :3] @ mesh.centroid + X_WP[:3, 3] + [0.0, 0.0, 0.03]
    turn = Rotation.from_euler("x", 70, degrees=True).as_matrix()
    slipped[:3, :3] = turn @ X_WP[:3, :3]
    slipped[:3, 3] = tcp + turn @ (X_WP[:3, 3] - tcp)
    X, _ = register(seen, model, slipped, observed_normals=seen_normals)
    assert pose_error(X, X_WP)[1] > 90.0, "ICP from the carried pose alone lands on the shell turned over"
    X, rms = register_near(seen, model, slipped, observed_normals=seen_normals)
    dp, dq = pose_error(X, X_WP)
    assert rms < 0.002 and dp < 0.004 and dq < 4.0, (rms, dp, dq)


def _lying_on_its_side(rng) -> tuple[trimesh.Trimesh, np.ndarray, np.ndarray]:
    mesh = _mug_shard()
    X_WP = np.eye(4)
    X_WP[:3, :3] = Rotation.from_euler("xz", [90, 35], degrees=True).as_matrix()
    X_WP[:3, 3] = [0.1, -0.2, 0.0]
    X_WP[2, 3] = -(mesh.vertices @ X_WP[:3, :3].T)[:, 2].min() + 0.001  # lowest point just above the table
    return mesh, X_WP, np.array([0.55, 0.0, 0.75])


def test_from_scratch_a_piece_on_the_table_is_not_registered_turned_over_and_the_result_repeats():
    rng = np.random.default_rng(3)
    mesh, X_WP, camera = _lying_on_its_side(rng)
    seen, seen_normals = _seen_from(mesh, X_WP, camera, rng)
    model = Model(*sample_surface(mesh, 2048, rng))
    step = max(1, len(seen) // 512)  # as skills/piece_poses.py thins it
    args = dict(starts=128, seed=0, observed_normals=seen_normals[::step],
                plausibility=Plausibility(seen, floor_z=0.0, viewpoint=camera))
    X, rms = register(seen[::step], model, **args)
    dp, dq = pose_error(X, X_WP)  # seen from the side, its turn about its own axis is the least pinned
    assert rms < 0.002 and dp < 0.004 and dq < 8.0, (rms, dp, dq)
    again, _ = register(seen[::step], Model(model.points, model.normals), **args)
    np.testing.assert_array_equal(again, X)


def test_a_start_turned_over_is_corrected_by_its_half_turn():
    rng = np.random.default_rng(4)
    mesh, X_WP, camera = _lying_on_its_side(rng)
    seen, seen_normals = _seen_from(mesh, X_WP, camera, rng)
    model = Model(*sample_surface(mesh, 2048, rng))
    plausibility = Plausibility(seen, floor_z=0.0, viewpoint=camera)
    fits = [icp(seen, model, X_WP @ turn, observed_normals=seen_normals) for turn in half_turns(model)]
    # ICP alone keeps each turned start turned over, and the plausibility penalty says so
    assert all(pose_error(X, X_WP)[1] > 90.0 for X, _ in fits)
    truth, truth_rms = icp(seen, model, X_WP, observed_normals=seen_normals)
    assert all(rms + plausibility.penalty(X, model) > truth_rms + plausibility.penalty(truth, model)
               for X, rms in fits)
    # the start's own half turns include the way back
    X, rms = fits[0]
    back = [icp(seen, model, X @ turn, observed_normals=seen_normals)[0] for turn in half_turns(model)]
    assert min(pose_error(Y, X_WP)[1] for Y in back) < 8.0


def test_batched_icp_gives_each_start_what_its_own_icp_gives():
    rng = np.random.default_rng(5)
    mesh = _mug_shard()
    model = Model(*sample_surface(mesh, 2048, rng))
    X_WP = np.eye(4)
    X_WP[:3, 3] = [0.0, 0.0, 0.1]
    seen, seen_normals = _seen_from(mesh, X_WP, np.array([0.55, 0.0, 0.75]), rng)
    starts = np.stack([X_WP @ turn for turn in np.concatenate([np.eye(4)[None], half_turns(model)])])
    X, rms = icp_batch(seen, model, starts, 20, seen_normals)
    for k, start in enumerate(starts):
        X_one, rms_one = icp(seen, model, start, iterations=20, observed_normals=seen_normals)
        np.testing.assert_allclose(X[k], X_one, atol=1e-9)
        assert abs(rms[k] - rms_one) < 1e-12


def test_point_to_plane_steps_settle_in_a_few_iterations_where_point_to_point_crawls():
    rng = np.random.default_rng(6)
    mesh, X_WP, seen, seen_normals = _tilted_shard_seen(rng)
    model = Model(*sample_surface(mesh, 2048, rng))
    guess = X_WP.copy()  # 10 deg about the world's z (the shell's turn about its own axis) and 9 mm off
    guess[:3, :3] = Rotation.from_euler("z", 10, degrees=True).as_matrix() @ guess[:3, :3]
    guess[:3, 3] += [0.006, -0.005, 0.004]
    X, _ = icp_batch(seen, model, guess[None], 3, seen_normals, plane=True)
    dp, dq = pose_error(X[0], X_WP)
    assert dp < 0.001 and dq < 1.0, (dp, dq)
    X, _ = icp_batch(seen, model, guess[None], 30, seen_normals)
    assert pose_error(X[0], X_WP)[1] > 3.0, "point-to-point is still sliding after 30 iterations"
