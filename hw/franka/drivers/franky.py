"""FR3 (system >= 5.9) through franky-control 2.0 (libfranka 0.21): `JointImpedanceTracker` streams the
targets into franky's C++ 1 kHz loop; the gripper runs on a thread of its own so a grasp never blocks
the stream."""
from __future__ import annotations

import importlib.metadata
import threading

import numpy as np

from hw.config import ArmControlConfig
from hw.franka.driver import ArmDriver, DriverFault, DriverInfo, Reading
from hw.franka.drivers.errors import error_names
from hw.franka.drivers.gripper import GripperWorker


class FrankyDriver(ArmDriver):
    def __init__(self, host: str, control: ArmControlConfig, realtime: bool = True) -> None:
        self._host, self._realtime = host, realtime
        self._kp, self._kd = np.asarray(control.kp), np.asarray(control.kd)
        self._robot = self._tracker = None
        self._gripper: GripperWorker | None = None
        self._lock = threading.Lock()

    def start(self) -> DriverInfo:
        import franky

        self._robot = franky.Robot(self._host, realtime_config=franky.RealtimeConfig.Enforce if self._realtime
                                   else franky.RealtimeConfig.Ignore)
        gripper = franky.Gripper(self._host)
        self._gripper = GripperWorker(
            move=lambda width, speed: gripper.move(width, speed),
            grasp=lambda width, speed, force: gripper.grasp(width, speed, force, epsilon_inner=width,
                                                            epsilon_outer=0.08),
            width=lambda: gripper.width)
        self._start_tracker()
        version = importlib.metadata.version("franky-control")
        return DriverInfo("franky", f"franky-control {version} (libfranka 0.21)", f"gripper server "
                          f"{gripper.server_version}", self._host)

    def _start_tracker(self) -> None:
        import franky

        self._tracker = franky.JointImpedanceTracker(self._robot, stiffness=self._kp, damping=self._kd)

    def read(self) -> Reading:
        import franky

        try:
            self._robot.poll_motion()  # raises the ControlException of a reflex the async motion hit
        except franky.ControlException as error:
            raise DriverFault(error_names(self._robot.state.last_motion_errors) or ("control_exception",),
                              str(error)) from None
        s = self._robot.state
        return Reading(time=s.time.to_sec(), q=np.array(s.q), dq=np.array(s.dq),
                       tau_ext=np.array(s.tau_ext_hat_filtered), gripper_width=self._gripper.width,
                       gripper_speed=self._gripper.speed, mode=s.robot_mode.name,
                       errors=error_names(s.current_errors))

    def time(self) -> float:
        return self._robot.state.time.to_sec()

    def command(self, q: np.ndarray, dq: np.ndarray) -> None:
        if not self._tracker.is_running:
            raise DriverFault(error_names(self._robot.state.last_motion_errors) or ("motion_stopped",),
                              "the impedance tracker is no longer in control")
        self._tracker.set_target(q, dq)

    def gripper(self, width: float, speed: float, max_force: float) -> None:
        self._gripper.request(width, speed, max_force)

    def control_success_rate(self) -> float | None:
        return float(self._robot.state.control_command_success_rate)

    def recover(self) -> None:
        self._robot.recover_from_errors()
        self._start_tracker()

    def stop(self) -> None:
        if self._tracker is not None and self._tracker.is_running:
            self._tracker.stop()  # franky's torque stop: ramps the torques down with the arm at rest
        self._tracker = None
        if self._gripper is not None:
            self._gripper.close()
            self._gripper = None
