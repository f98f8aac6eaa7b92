"""The hand model the grasp planners share (skills/hand.py)."""
import numpy as np

from skills.hand import (FINGER_OPEN_HALF, PAD_POINTS_XZ, PointSets, clear_once_assembled, contacts_hold_without_pivot,
                         hands_collide, held_finger_half, holds_without_pivot, pad_contacts, pad_support,
                         points_in_hand, pregrasp_width, pregrasp_widths)


def _wall(top_z: float, thickness: float = 0.005, slant: float = 0.0) -> np.ndarray:
    """A wall between the fingers (TCP frame: y the finger line, z the approach), its top edge at
    TCP z = `top_z` (the material lies at z >= top_z: further along the approach); `slant`: how much
    thicker it gets per metre along z."""
    x, z = np.meshgrid(np.linspace(-0.02, 0.02, 41), np.linspace(top_z, 0.03, 60))
    x, z = x.ravel(), z.ravel()
    half = thickness / 2 + slant * (z - top_z)
    return np.vstack([np.column_stack([x, s * half, z]) for s in (-1.0, 1.0)])


def test_a_wall_deep_between_the_pads_is_held_without_pivot():
    wall = _wall(top_z=-0.015)
    plus, minus = pad_support(wall)
    assert plus == minus == set(PAD_POINTS_XZ)
    assert holds_without_pivot(wall)


def test_a_rim_under_one_row_of_pad_points_would_pivot():
    rim = _wall(top_z=0.002)  # only the row nearer the fingertips reaches the material
    assert {z for _, z in pad_support(rim)[0]} == {max(z for _, z in PAD_POINTS_XZ)}
    assert not holds_without_pivot(rim)


def test_a_wedge_touches_at_its_widest_line_only():
    wedge = _wall(top_z=-0.015, slant=0.3)  # 3 mm wider per cm: the fingers stop on its far end
    assert not holds_without_pivot(wedge)


def test_nothing_between_the_pads_opens_fully_and_holds_nothing():
    far = np.array([[0.0, 0.0, 0.2]])
    assert pregrasp_width(far) == 0.08
    assert not holds_without_pivot(far)
    assert pregrasp_width(_wall(-0.015, thickness=0.01)) == 0.01 + 0.02


def test_hands_side_by_side_collide_and_clear_once_apart():
    a, b = np.eye(4), np.eye(4)
    b[0, 3] = 0.05  # 5 cm apart across the pads: palms (7 cm across) and wrists (9 cm) overlap
    assert hands_collide(a, b)
    b[0, 3] = 0.095
    assert not hands_collide(a, b)
    assert hands_collide(a, b, margin=0.006)


def test_a_hand_is_clear_once_assembled_only_if_the_other_piece_never_passes_through_it():
    rng = np.random.default_rng(0)
    other = rng.uniform([-0.03, -0.03, 0.0], [0.03, 0.03, 0.06], size=(2000, 3))  # a block above the seam z = 0
    hand = np.eye(4)  # approaching upwards, its fingertips 1.2 cm above the TCP: 1.8 cm below the block
    hand[:3, 3] = [0.0, 0.0, -0.03]
    from_below = np.outer(np.linspace(0.0, 0.15, 7), [0.0, 0.0, -1.0])  # its piece comes in from below
    from_above = -from_below  # ... from above: the fingers pass through the block on the way in
    assert clear_once_assembled(hand, [other], [], np.zeros((1, 3)), 0.005)
    assert clear_once_assembled(hand, [other], [], from_below, 0.005)
    assert not clear_once_assembled(hand, [other], [], from_above, 0.005)
    assert not clear_once_assembled(hand, [other], [], np.zeros((1, 3)), 0.02), "the margin counts"
    beside = hand.copy()
    beside[:3, 3] += [0.0, 0.05, 0.0]
    assert not clear_once_assembled(hand, [other], [beside], np.zeros((1, 3)), 0.005)


def _head_on(y: float) -> np.ndarray:
    """A hand at (0, y, 0) approaching along -z: facing a hand at the origin that approaches along +z."""
    X = np.diag([1.0, -1.0, -1.0, 1.0])
    X[1, 3] = y
    return X


def test_hands_holding_small_pieces_clear_where_open_ones_would_meet():
    a, b = np.eye(4), _head_on(0.1)  # fingertips side by side, 10 cm apart along the finger line
    assert hands_collide(a, b), "open, the fingers reach 6.6 cm to each side"
    assert not hands_collide(a, b, 0.005, (0.01, 0.01)), "closed on 2 cm pieces: 2.8 cm between the fingers"
    assert not clear_once_assembled(a, [], [b], np.zeros((1, 3)), 0.005)
    assert clear_once_assembled(a, [], [b], np.zeros((1, 3)), 0.005, finger_half=0.01, other_halves=[0.01])
    assert not clear_once_assembled(a, [], [b], np.zeros((1, 3)), 0.005, finger_half=0.01, other_halves=[0.04])


def test_the_batched_checks_are_those_of_each_set_alone():
    rng = np.random.default_rng(3)
    sets = [_wall(-0.015), _wall(0.002), _wall(-0.015, slant=0.3), np.array([[0.0, 0.0, 0.2]]), np.zeros((0, 3)),
            rng.uniform(-0.03, 0.03, size=(300, 3))]
    batch = PointSets(np.concatenate(sets), np.repeat(np.arange(len(sets)), [len(s) for s in sets]), len(sets))
    contacts = pad_contacts(batch)
    for k, points in enumerate(sets):
        plus, minus = pad_support(points)
        assert {xz for xz, pressed in zip(PAD_POINTS_XZ, contacts[k, 0]) if pressed} == plus
        assert {xz for xz, pressed in zip(PAD_POINTS_XZ, contacts[k, 1]) if pressed} == minus
        assert contacts_hold_without_pivot(contacts[k]) == holds_without_pivot(points)
        assert pregrasp_widths(batch)[k] == pregrasp_width(points)


def test_the_fingers_stop_on_the_widest_material_between_the_pads():
    assert abs(held_finger_half(_wall(-0.015, thickness=0.01)) - 0.005) < 1e-9
    assert held_finger_half(np.array([[0.0, 0.0, 0.2]])) == FINGER_OPEN_HALF  # nothing there: open
    beside = _wall(-0.015, thickness=0.01) + np.array([0.05, 0.0, 0.0])  # beside the pads, not between them
    assert held_finger_half(beside) == FINGER_OPEN_HALF


def test_a_point_beside_the_closed_fingers_is_outside_the_hand():
    point = np.array([[0.0, 0.04, 0.0]])  # 4 cm out along the finger line, level with the pads
    assert points_in_hand(point)  # the open fingers sweep to 6.6 cm
    assert not points_in_hand(point, 0.005, finger_half=0.005)


def test_the_palm_of_the_model_is_where_the_sim_hands_collision_hull_is():
    """Material between the fingers deeper than the hull's face meets the palm in the sim (the planners'
    box model must not let a grasp reach deeper than the real hand can)."""
    import trimesh

    from hw.panda.model import TCP_OFFSET_M, franka_panda_dir
    from skills.hand import FINGER_LEN, PALM_DEPTH

    hull = trimesh.load(franka_panda_dir() / "meshes/collision/hand.obj", force="mesh")
    low, high = hull.bounds[:, 2]
    assert abs((TCP_OFFSET_M - FINGER_LEN) - high) < 5e-4  # the palm's face, along the hand's z
    assert abs((TCP_OFFSET_M - FINGER_LEN - PALM_DEPTH) - low) < 5e-4
    beside = np.array([[0.0, 0.08, -FINGER_LEN]])  # beside the open fingers, level with the palm's face
    assert not points_in_hand(beside + [0.0, 0.0, 0.003])
    assert points_in_hand(beside - [0.0, 0.0, 0.003])


def test_a_hand_is_on_its_side_of_a_plane_only_with_all_of_it_there():
    from skills.hand import WRIST_END, on_own_side
    top_down = np.eye(4)
    top_down[:3, :3] = np.diag([1.0, -1.0, -1.0])  # approach -z, fingers closing along y
    top_down[:3, 3] = [0.1, 0.0, 0.05]
    assert on_own_side(top_down, np.array([1.0, 0.0, 0.0]), 0.0, 0.005)  # 10 cm past the plane, 4.5 cm half-wide
    assert not on_own_side(top_down, np.array([1.0, 0.0, 0.0]), 0.07, 0.005)  # the wrist's side reaches across
    assert not on_own_side(top_down, np.array([0.0, 0.0, -1.0]), -0.05 - WRIST_END + 0.01, 0.0)  # along z: the wrist
