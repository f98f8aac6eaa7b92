"""The verdict's metrics from known poses and contacts."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from hw.backend import Contact, GroundTruth
from runtime.assembly_metrics import (AssemblyMetrics, assembly_metrics, PushContacts, contact_problems, judge,
                                      object_size)
from skills.geometry import pose_error as relative_error

PARTS = {"left": "piece_0", "right": "piece_1"}


@dataclass
class _Piece:
    name: str
    box: trimesh.Trimesh

    def mesh(self) -> trimesh.Trimesh:
        return self.box


@dataclass
class _Asset:
    pieces: tuple


class _KnownTruth(GroundTruth):
    """Fixed poses and contacts, as the sim would report them."""

    def __init__(self, poses, contacts):
        self._poses, self._contacts = poses, contacts

    def object_poses(self):
        return self._poses

    def contacts(self):
        return self._contacts

    def body_pose(self, body):
        raise KeyError(body)


def _pose(rotvec_deg=(0, 0, 0), xyz=(0, 0, 0)) -> np.ndarray:
    X = np.eye(4)
    X[:3, :3] = Rotation.from_rotvec(np.radians(rotvec_deg)).as_matrix()
    X[:3, 3] = xyz
    return X


def _asset() -> _Asset:
    a = trimesh.creation.box(extents=(0.1, 0.05, 0.2))
    return _Asset((_Piece("piece_0", a), _Piece("piece_1", a.copy())))


def test_relative_error_of_known_poses():
    dp, dq = relative_error(_pose(xyz=(0.1, 0.2, 0.3)), _pose((0, 0, 25), (0.1, 0.2, 0.34)))
    assert np.isclose(dp, 0.04) and np.isclose(dq, 25.0)
    assert relative_error(_pose(), _pose()) == (0.0, 0.0)


def test_object_size_is_the_largest_side():
    assert np.isclose(object_size(_asset()), 0.2)


def test_assembled_pieces_succeed_both_ways():
    truth = _KnownTruth({"piece_0": _pose(xyz=(0, 0, 0.3)), "piece_1": _pose((0, 4, 0), (0.005, 0, 0.3))}, [])
    m = assembly_metrics(truth, _asset(), PARTS)
    assert m.success_paper and m.success_strict
    assert np.isclose(m.delta_p_m, 0.005) and np.isclose(m.delta_q_deg, 4.0)


def test_paper_threshold_scales_with_the_object():
    # 5 cm apart: half the object's 20 cm size passes the paper's test, not the strict 1 cm.
    truth = _KnownTruth({"piece_0": _pose(), "piece_1": _pose(xyz=(0.05, 0, 0))}, [])
    m = assembly_metrics(truth, _asset(), PARTS)
    assert m.success_paper and not m.success_strict
    far = _KnownTruth({"piece_0": _pose(), "piece_1": _pose(xyz=(0.11, 0, 0))}, [])
    assert not assembly_metrics(far, _asset(), PARTS).success_paper
    turned = _KnownTruth({"piece_0": _pose(), "piece_1": _pose((31, 0, 0))}, [])
    assert not assembly_metrics(turned, _asset(), PARTS).success_paper


def test_bad_contacts():
    contacts = [Contact("left/panda_leftfinger", "piece_0", 5.0),  # its own piece: fine
                Contact("piece_1", "right/panda_rightfinger", 5.0),  # its own piece: fine
                Contact("left/panda_hand", "piece_1", 2.0),  # the other piece: bad
                Contact("piece_0", "piece_1", 3.0)]
    bad, robots = contact_problems(contacts, PARTS)
    assert bad == ["left:left/panda_hand-piece_1"] and not robots
    bad, robots = contact_problems([Contact("left/panda_leftfinger", "right/panda_hand", 1.0)], PARTS)
    assert robots and bad == ["left/panda_leftfinger-right/panda_hand"]
    truth = _KnownTruth({"piece_0": _pose(), "piece_1": _pose()}, contacts)
    m = assembly_metrics(truth, _asset(), PARTS)
    assert not m.success_paper and not m.success_strict



def test_a_cap_turned_about_the_neck_axis_is_still_seated():
    """Bottle and cap are axisymmetric: a turn about z is no error; a tilt is."""
    asset = _Asset(_asset().pieces)
    asset.kind = "bottle_cap"
    parts = {"left": "piece_0", "right": "piece_1"}
    turned = assembly_metrics(_KnownTruth({"piece_0": _pose(), "piece_1": _pose((0, 0, 170))}, []), asset, parts)
    assert turned.delta_q_deg < 1e-6 and turned.success_strict
    tilt = _pose()
    tilt[:3, :3] = Rotation.from_rotvec(np.radians([12, 0, 0])).as_matrix() @ _pose((0, 0, 170))[:3, :3]
    tilted = assembly_metrics(_KnownTruth({"piece_0": _pose(), "piece_1": tilt}, []), asset, parts)
    assert abs(tilted.delta_q_deg - 12) < 1e-6 and not tilted.success_strict
    fractured = assembly_metrics(_KnownTruth({"piece_0": _pose(), "piece_1": _pose((0, 0, 170))}, []), _asset(), parts)
    assert abs(fractured.delta_q_deg - 170) < 1e-6


def _verdict(status: str = "succeeded"):
    from runtime.verdict import Verdict

    return Verdict(status=status, failed_state=None, reason="contact felt", sim_time=18.8, wall_time=30.0,
                   transitions=[{"state": "pick"}, {"state": "align"}, {"state": "assemble"}])


def _cfg(success: str):
    from runtime.config import load_config

    return load_config(Path(__file__).resolve().parents[2] / "robot.yaml", [f"task.success={success}"])


def test_a_run_that_does_not_assemble_fails_in_its_last_state_saying_how_far_off():
    """seed 0's outcome: 11.6 cm / 33 deg apart, right/panda_link7 on piece_0: the skills said succeeded."""
    m = AssemblyMetrics(0.116, 33.0, ["right:piece_0-right/panda_link7"], object_size_m=0.19)
    v = _verdict()
    judge(v, m, _cfg("assembled_paper"))
    assert v.status == "failed" and v.failed_state == "assemble" and v.failed_phase == "assemble"
    assert "11.6 cm / 33.0 deg apart" in v.reason and "right/panda_link7 on piece_0" in v.reason
    assert "at most 9.5 cm / 30 deg" in v.reason


def test_the_criterion_decides_which_metric_counts():
    loose = AssemblyMetrics(0.03, 5.0, [], object_size_m=0.19, success_paper=True, success_strict=False)
    paper, strict, done = _verdict(), _verdict(), _verdict()
    judge(paper, loose, _cfg("assembled_paper"))
    judge(strict, loose, _cfg("assembled_strict"))
    judge(done, None, _cfg("done"))
    assert paper.status == "succeeded" and done.status == "succeeded"
    assert strict.status == "failed" and "3.0 cm / 5.0 deg apart (at most 1.0 cm / 10 deg)" in strict.reason


def test_a_failed_run_keeps_its_own_reason():
    v = _verdict("failed")
    v.reason = "no grasp"
    judge(v, AssemblyMetrics(0.3, 80.0, [], object_size_m=0.19), _cfg("assembled_paper"))
    assert v.reason == "no grasp"


def test_what_met_during_the_push_is_named_where_the_end_no_longer_shows_it():
    """Heuristic seed 2 (Bowl): the push stopped with left's hand on piece_1, which the hand then left; the
    pieces ended 12.2 cm apart with no bad contact."""
    truth = _KnownTruth({"piece_0": _pose(), "piece_1": _pose(xyz=(0, 0.123, 0))},
                        [Contact("left/panda_leftfinger", "piece_0", 30.0)])
    task = SimpleNamespace(asset=_asset(), parts={})
    push = PushContacts(truth, task, every=2)
    push.enter("assemble")
    push.tick(13.0, False)  # the parts are not settled yet: nothing is judged
    task.parts = dict(PARTS)
    for t in (13.1, 13.2):
        push.tick(t, False)
    assert push.first is None  # its own piece only
    truth._contacts = [*truth._contacts, Contact("left/panda_hand", "piece_1", 8.3)]
    push.tick(13.26, True)  # a skill step runs: not read
    push.tick(13.27, False)
    push.tick(13.28, False)  # every second tick
    assert push.first == {"time": 13.28, "contacts": ["left:left/panda_hand-piece_1"], "delta_p_m": 0.123}
    truth._contacts = truth._contacts[:1]
    push.tick(13.3, False)
    assert push.first["time"] == 13.28  # the first one stays

    v = _verdict()
    v.push_contact = push.first
    judge(v, AssemblyMetrics(0.122, 6.2, [], object_size_m=0.19), _cfg("assembled_paper"))
    assert v.status == "failed" and "12.2 cm / 6.2 deg apart" in v.reason
    assert v.reason.endswith("; during the push, at 13.28 s with the pieces 12.3 cm apart: left/panda_hand on piece_1")
    still = _verdict()  # still touching at the end: named once, as a bad contact
    still.push_contact = push.first
    judge(still, AssemblyMetrics(0.122, 6.2, push.first["contacts"], object_size_m=0.19), _cfg("assembled_paper"))
    assert "bad contact: left/panda_hand on piece_1" in still.reason and "during the push" not in still.reason

    push.enter("assemble")  # a new attempt starts afresh
    assert push.first is None
    push.enter("align")
    truth._contacts = [*truth._contacts, Contact("left/panda_hand", "piece_1", 8.3)]
    push.tick(20.0, False)
    push.tick(20.1, False)
    assert push.first is None  # only while assembling
