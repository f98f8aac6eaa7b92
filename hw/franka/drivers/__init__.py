"""The drivers a bridge can run, by `backend.franka.drivers.<arm>`. Each imports its library when it
starts, so that only the bridge process on a robot PC ever loads libfranka."""
from __future__ import annotations

from hw.config import ArmControlConfig
from hw.franka.config import Driver
from hw.franka.driver import ArmDriver


def make_driver(kind: Driver, host: str, control: ArmControlConfig, realtime: bool = True) -> ArmDriver:
    """`realtime`: libfranka refuses to run without a real-time kernel (False only for an emulator)."""
    if kind == "franky":
        from hw.franka.drivers.franky import FrankyDriver

        return FrankyDriver(host, control, realtime)
    from hw.franka.drivers.panda_py import PandaPyDriver

    return PandaPyDriver(host, control, realtime)

