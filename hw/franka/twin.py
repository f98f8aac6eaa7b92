"""The sim twin: the Drake sim behind real bridges, so the runtime's whole Zenoh path runs with no robot.

Both arms live in one plant (that is what the sim is: one contact world for both hands and the pieces),
so one twin process serves every arm's bridge keys, each arm behind its own `ArmBridge` and watchdog
exactly as on a robot PC; only the driver differs. The plant steps one control period per tick, paced
by the wall clock, and is the robot's clock (`time`). Camera frames are rendered on the twin's control
thread, between ticks (VTK's GL context belongs to the thread that made it): the plant waits for a
render as the runtime's loop does for the frame. The arms' drivers keep the targets the bridges send them
and hand them to the plant as it steps (on the control thread), so a set point's callback never touches
the plant while it steps."""
from __future__ import annotations

import numpy as np
import zenoh

from hw.franka.driver import ArmDriver, DriverInfo, Reading
from hw.franka.keys import BridgeKeys
from hw.franka.messages import encode_frame
from hw.franka.pacing import Periodic
from hw.loop_calls import LoopCalls
from hw.sim.backend import SimBackend
from hw.types import GripperCommand, JointCommand
from transport.rpc import encode_error


class TwinRig:
    """The plant, its pace and its cameras."""

    def __init__(self, sim: SimBackend, period_s: float, reply_timeout_s: float) -> None:
        self.sim = sim
        self.pacer = Periodic(period_s)
        self._reply_timeout_s = reply_timeout_s
        self._renders: LoopCalls[bytes] = LoopCalls()
        self._queryables: list[zenoh.Queryable] = []
        self._drivers: list[TwinArmDriver] = []

    def driver(self, arm: str) -> TwinArmDriver:
        """Arm `arm` of the plant, as a bridge's driver."""
        self._drivers.append(TwinArmDriver(self, arm))
        return self._drivers[-1]

    def serve_cameras(self, session: zenoh.Session, keys: BridgeKeys) -> None:
        for camera in self.sim.cameras():
            self._queryables.append(session.declare_queryable(keys.frame(camera), self._on_frame(camera),
                                                              complete=True))

    def _on_frame(self, camera: str):
        def on_query(query: zenoh.Query) -> None:
            done = self._renders.submit(lambda: encode_frame(self.sim.frame(camera)))
            with query:
                try:
                    query.reply(query.key_expr, done.result(timeout=self._reply_timeout_s))
                except Exception as error:  # noqa: BLE001 - the runtime gets the problem as an error reply
                    query.reply_err(encode_error("camera", f"{type(error).__name__}: {error}"))
        return on_query

    def between_ticks(self) -> None:
        """At the end of a period (after the set points that came during it were applied): hand the plant
        the arms' targets, render the frames asked for, step the plant one period; the next tick reads it."""
        for driver in self._drivers:
            driver.hand_over()
        self._renders.serve()
        self.sim.wait_tick()

    def close(self) -> None:
        for queryable in self._queryables:
            queryable.undeclare()
        self._queryables.clear()
        self.sim.close()


class TwinArmDriver(ArmDriver):
    """One arm of the twin's plant, as a driver: no reflexes, no versions but Drake's."""

    def __init__(self, rig: TwinRig, arm: str) -> None:
        self._sim, self._arm = rig.sim, arm
        self._target: JointCommand | None = None

    def start(self) -> DriverInfo:
        import pydrake

        return DriverInfo("twin", f"drake {getattr(pydrake, '__version__', '')}".strip(), "sim twin", "sim")

    def read(self) -> Reading:
        state = self._sim.read(self._arm)
        tau_ext = state.tau_ext
        return Reading(time=self._sim.time(), q=np.array(state.q), dq=np.array(state.dq),
                       tau_ext=np.zeros(7) if tau_ext is None else np.array(tau_ext),
                       gripper_width=state.gripper_width, gripper_speed=state.gripper_speed, mode="Move", errors=())

    def command(self, q: np.ndarray, dq: np.ndarray) -> None:
        """Kept for the plant's next step (any thread: one reference assignment)."""
        self._target = JointCommand(q, dq)

    def hand_over(self) -> None:
        """The newest target to the plant (the control thread, before it steps)."""
        target, self._target = self._target, None
        if target is not None:
            self._sim.command(self._arm, target)

    def gripper(self, width: float, speed: float, max_force: float) -> None:
        self._sim.gripper(self._arm, GripperCommand(width, max_force))

    def control_success_rate(self) -> float | None:
        return 1.0

    def recover(self) -> None:
        """The sim raises no reflexes: nothing to clear."""

    def stop(self) -> None:
        """The plant stops with the process."""
