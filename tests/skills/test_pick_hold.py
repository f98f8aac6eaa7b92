"""`pick`'s hold test after the lift (skills/pick/skill.py): fingers that keep closing while the piece hangs
in the grip are a slide, and that hand's grasp is refused; a grip that holds still passes, and so does one
that slid and then held still."""
from __future__ import annotations

from dataclasses import dataclass, replace

from skills.pick.params import PickParams
from skills.pick.skill import PickSkill
from tests.skills.fake_robot import FakeController, drive, fake_context


@dataclass
class SlidingGrip(FakeController):
    """The right hand's piece slides along a taper: its fingers close at `closing_mps`; the left holds."""

    closing_mps: float = 0.0
    until_s: float = float("inf")  # when the slide stops

    def tick(self) -> None:
        super().tick()
        for arm, closing in (("left", 0.0), ("right", self.closing_mps)):
            self.measured[arm] = replace(self.measured[arm], gripper_width=0.05 - closing * min(self.now, self.until_s))


def hold_test(closing_mps: float, until_s: float = float("inf")) -> dict[str, str]:
    robot = SlidingGrip(closing_mps=closing_mps, until_s=until_s)
    robot.tick()  # the fingers already closed on the piece
    skill = PickSkill(PickParams(), fake_context(robot))
    return drive(skill._hold_test(["left", "right"]), robot)[0]


def test_a_piece_sliding_in_the_grip_fails_the_hold_test_and_a_held_one_passes():
    slid = hold_test(0.02)  # 6 mm in each 0.3 s window
    assert list(slid) == ["right"] and "slid in the grip" in slid["right"], slid
    assert hold_test(0.003) == {}  # 0.9 mm per window: the piece turning slowly in the pads, held


def test_a_piece_that_slid_and_then_held_still_passes_and_one_that_kept_sliding_does_not():
    assert hold_test(0.02, until_s=0.25) == {}  # 5 mm, then still through the second window
    slid = hold_test(0.02, until_s=0.45)  # still closing fast in the second window
    assert list(slid) == ["right"] and "slid in the grip" in slid["right"], slid
