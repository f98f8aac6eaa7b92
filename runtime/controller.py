"""The fixed-rate controller: each tick it reads both arms, advances each arm's ruckig trajectory one
period towards its goal, and sends the resulting set points. Skills only set goals; nothing reaches the
backend without passing through here.

Two threads use it: the control thread (the loop in runtime/loop.py: `update`, `read`, `halt`) and the
current skill's worker thread (goals, camera frames). One lock keeps them apart, and goals are taken only
from the control thread and the thread the task machine granted (`grant`): a cancelled skill still
computing on its old thread can never move the arms. Camera frames are taken on the control thread
(`serve_requests`, called by the loop every period): a renderer's GL context belongs to the thread that
made it, and a real camera's frame is best stamped at a tick."""
from __future__ import annotations

import threading
from typing import Callable, TypeVar

import numpy as np

from hw.backend import Backend
from hw.loop_calls import LoopCalls
from hw.types import ArmState, Frame, GripperCommand, JointCommand
from runtime.config.schema import RobotConfig
from runtime.skill_worker import SkillCancelled
from runtime.trajectory import JointTrajectory


T = TypeVar("T")


class Controller:
    def __init__(self, backend: Backend, cfg: RobotConfig):
        self.backend = backend
        self.arms = cfg.arm_names
        self.dt = 1.0 / cfg.controller.rate_hz
        self.gripper_force_max = cfg.controller.gripper.max_force_n
        self.measured: dict[str, ArmState] = {a: backend.read(a) for a in self.arms}
        self.traj = {a: JointTrajectory(self.dt, cfg.limits, self.measured[a].q) for a in self.arms}
        self.gripper_cmd = {a: GripperCommand(self.measured[a].gripper_width, self.gripper_force_max) for a in self.arms}
        self.ticks = 0
        self.halted = False  # a fault stopped the arms; goals are refused from then on
        self.setpoints_sent = 0  # joint commands sent to the backend (both arms)
        self.now = backend.time()  # the robot's clock at the last read (what skills see as the time)
        self._lock = threading.RLock()
        self._control_thread = threading.get_ident()
        self._commander: int | None = None
        self._requests: LoopCalls = LoopCalls(passes=BaseException)  # the asking thread gets every error

    # --- who may set goals ------------------------------------------------------------------------
    def grant(self, thread_id: int | None) -> None:
        """Let `thread_id` (the current skill's worker) set goals; None: only the control thread."""
        self._commander = thread_id

    def _check_caller(self) -> None:
        caller = threading.get_ident()
        if caller != self._control_thread and caller != self._commander:
            raise SkillCancelled(f"thread {threading.current_thread().name} may not command the arms")

    # --- goals (what skills set) -------------------------------------------------------------
    def move_to(self, arm: str, q: np.ndarray, speed: float = 1.0, accel: float | None = None) -> bool:
        self._check_caller()
        with self._lock:
            if self.halted:
                return False
            return self.traj[arm].move_to(q, speed, accel)

    def set_gripper(self, arm: str, width: float, max_force: float | None = None) -> None:
        self._check_caller()
        with self._lock:
            if self.halted:
                return
            force = self.gripper_force_max if max_force is None else min(max_force, self.gripper_force_max)
            self.gripper_cmd[arm] = GripperCommand(float(np.clip(width, 0.0, 0.08)), float(force))
            self.backend.gripper(arm, self.gripper_cmd[arm])

    def halt(self) -> None:
        """Bring both arms to rest within the limits and refuse further goals (faults, Ctrl-C)."""
        with self._lock:
            self.halted = True
            self._commander = None
            for a in self.arms:
                self.traj[a].hold()

    # --- what skills read besides the arms' state -----------------------------------------------
    def frame(self, camera: str) -> Frame:
        """A camera frame of the robot as it is now, taken on the control thread (the sim renders it
        there; in real time that tick waits for the render)."""
        return self._on_control_thread(lambda: self.backend.frame(camera))

    def _on_control_thread(self, call: Callable[[], T]) -> T:
        if threading.get_ident() == self._control_thread:
            return call()
        done = self._requests.submit(lambda: self._locked(call))
        while True:  # short waits, so that a cancel (an exception raised into this thread) gets through
            try:
                return done.result(timeout=0.05)
            except TimeoutError:
                continue

    def serve_requests(self) -> None:
        """Run what the skill's thread asked the control thread to do (the loop calls this every period)."""
        self._requests.serve()

    def _locked(self, call: Callable[[], T]) -> T:
        with self._lock:
            return call()

    def arrived(self, arm: str, tol: float = 2e-3) -> bool:
        t = self.traj[arm]
        return t.finished and float(np.max(np.abs(self.measured[arm].q - t.target))) < tol

    # --- the loop body ---------------------------------------------------------------------------
    def update(self) -> None:
        """Advance every trajectory one period and send the set points."""
        with self._lock:
            for a in self.arms:
                t = self.traj[a]
                t.step()
                self.backend.command(a, JointCommand(t.q, t.dq))
            self.setpoints_sent += len(self.arms)

    def step_plant(self) -> None:
        """Wait for the robot's next tick (the sim steps its plant one period)."""
        with self._lock:
            self.backend.wait_tick()

    def read(self) -> None:
        with self._lock:
            for a in self.arms:
                self.measured[a] = self.backend.read(a)
            self.now = self.backend.time()
        self.ticks += 1
