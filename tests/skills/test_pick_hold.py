"""`pick`'s hold test after the lift (skills/pick/skill.py): fingers that keep closing while the piece hangs
in the grip are a slide, and that hand's grasp is refused; a grip that holds still passes."""
from __future__ import annotations

from dataclasses import dataclass, replace

from skills.pick.params import PickParams
from skills.pick.skill import PickSkill
from tests.skills.fake_robot import FakeController, drive, fake_context


@dataclass
class SlidingGrip(FakeController):
    """The right hand's piece slides along a taper: its fingers close at `closing_mps`; the left holds."""

    closing_mps: float = 0.0

    def tick(self) -> None:
        super().tick()
        for arm, closing in (("left", 0.0), ("right", self.closing_mps)):
            self.measured[arm] = replace(self.measured[arm], gripper_width=0.05 - closing * self.now)


def hold_test(closing_mps: float) -> dict[str, str]:
    robot = SlidingGrip(closing_mps=closing_mps)
    robot.tick()  # the fingers already closed on the piece
    skill = PickSkill(PickParams(), fake_context(robot))
    return drive(skill._hold_test(["left", "right"]), robot)[0]


def test_a_piece_sliding_in_the_grip_fails_the_hold_test_and_a_held_one_passes():
    slid = hold_test(0.005)  # 1.5 mm in the 0.3 s test
    assert list(slid) == ["right"] and "slid in the grip" in slid["right"], slid
    assert hold_test(0.0005) == {}  # 0.15 mm: the pads settling, not a slide
