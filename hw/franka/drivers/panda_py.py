"""The Panda (FER, system 4.2.1+) through panda-python 1.1 (libfranka 0.9.2): its C++ joint impedance
controller (`controllers.JointPosition`) tracks the targets; errors surface only through
`raise_error()`, which the driver asks every read."""
from __future__ import annotations

import importlib.metadata

import numpy as np

from hw.config import ArmControlConfig
from hw.franka.driver import ArmDriver, DriverFault, DriverInfo, Reading
from hw.franka.drivers.errors import error_names
from hw.franka.drivers.gripper import GripperWorker


class PandaPyDriver(ArmDriver):
    def __init__(self, host: str, control: ArmControlConfig, realtime: bool = True) -> None:
        self._host, self._realtime = host, realtime
        self._kp, self._kd = np.asarray(control.kp), np.asarray(control.kd)
        self._panda = self._controller = None
        self._gripper: GripperWorker | None = None

    def start(self) -> DriverInfo:
        import panda_py
        from panda_py import libfranka

        self._panda = panda_py.Panda(self._host, realtime_config=libfranka.RealtimeConfig.kEnforce if self._realtime
                                     else libfranka.RealtimeConfig.kIgnore)
        gripper = libfranka.Gripper(self._host)
        self._gripper = GripperWorker(
            move=lambda width, speed: gripper.move(width, speed),
            grasp=lambda width, speed, force: gripper.grasp(width, speed, force, width, 0.08),
            width=lambda: gripper.read_once().width)
        self._start_controller()
        version = importlib.metadata.version("panda-python")
        return DriverInfo("panda_py", f"panda-python {version} (libfranka 0.9.2)",
                          f"gripper server {gripper.server_version()}", self._host)

    def _start_controller(self) -> None:
        from panda_py import controllers

        self._controller = controllers.JointPosition(stiffness=self._kp, damping=self._kd)
        self._panda.start_controller(self._controller)

    def read(self) -> Reading:
        try:
            self._panda.raise_error()
        except RuntimeError as error:
            raise DriverFault(error_names(self._panda.get_state().last_motion_errors) or ("control_exception",),
                              str(error)) from None
        s = self._panda.get_state()
        return Reading(time=s.time.to_sec(), q=np.array(s.q), dq=np.array(s.dq),
                       tau_ext=np.array(s.tau_ext_hat_filtered), gripper_width=self._gripper.width,
                       gripper_speed=self._gripper.speed, mode=s.robot_mode.name, errors=error_names(s.current_errors))

    def time(self) -> float:
        return self._panda.get_state().time.to_sec()

    def command(self, q: np.ndarray, dq: np.ndarray) -> None:
        self._controller.set_control(q, dq)

    def gripper(self, width: float, speed: float, max_force: float) -> None:
        self._gripper.request(width, speed, max_force)

    def control_success_rate(self) -> float | None:
        return float(self._panda.get_state().control_command_success_rate)

    def recover(self) -> None:
        self._panda.recover()
        self._start_controller()

    def stop(self) -> None:
        if self._panda is not None and self._controller is not None:
            self._panda.stop_controller()
        self._controller = None
        if self._gripper is not None:
            self._gripper.close()
            self._gripper = None
