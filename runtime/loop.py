"""The control loop: the one place that owns the clock.

Every period the loop checks for a stop request, a lost service and a skill computing past its state's
timeout, then ticks: the controller advances the trajectories and sends set points, the scene is
recorded, the robot steps, the arms are read. The current skill's body runs on its own thread
(runtime/skill_worker.py), and `controller.clock` says what a tick does while it computes:

- `lockstep` (the sim's default): the plant waits for the skill's step, so a seed gives one episode bit
  for bit, whatever the machine's speed; the loop still wakes every period of wall time to check the
  stop flag, the services and the computation's timeout.
- `realtime` (what real arms need; also runs on the sim): ticks follow the wall clock, and the arms hold
  or follow their current trajectory while the skill computes beside the loop.
"""
from __future__ import annotations

import sys
import time
from collections.abc import Callable, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field

from hw.realtime_priority import fifo_priority
from runtime.controller import Controller
from runtime.recorder import Recorder
from runtime.scene_log import SceneLogger
from runtime.services_link import ServiceLost, Services
from runtime.stop import Interrupted, StopFlag
from runtime.task import TaskMachine

HALT_S = 0.3  # after a stop, keep ticking this long so the arms come to rest under the controller


@dataclass
class LoopTiming:
    """Where the loop's wall time went, per tick: the skill's step (its perception, planning, IK; in
    lockstep the loop waits for it, in real time it runs beside the tick), control (trajectories,
    commands, state read, fault checks), recording (scene logging incl. camera renders), plant (the
    backend's step). `waits` counts the periods the loop woke while a skill computed; `tick_wall_s` is
    the wall time between the starts of consecutive ticks (real time: the period plus jitter)."""

    loop_wall_s: float = 0.0
    skill_s: list[float] = field(default_factory=list)
    control_s: list[float] = field(default_factory=list)
    record_s: list[float] = field(default_factory=list)
    plant_s: list[float] = field(default_factory=list)
    tick_wall_s: list[float] = field(default_factory=list)
    waits: int = 0
    setpoints_sent: int = 0


class ControlLoop:
    def __init__(self, clock_mode: str, controller: Controller, machine: TaskMachine, recorder: Recorder,
                 scene: SceneLogger | None, services: Services, stop: StopFlag, max_sim_time_s: float,
                 timing: LoopTiming | None = None, realtime_priority: int | None = None,
                 observers: Sequence[Callable[[float, bool], None]] = ()):
        """`realtime_priority`: the loop's thread runs SCHED_FIFO at it under the realtime clock
        (hw/realtime_priority.py); None, or the lockstep clock: time-shared. `observers`: called every tick
        after the plant's step, on the control thread, with the robot time and whether a skill step runs."""
        if clock_mode not in ("lockstep", "realtime"):
            raise ValueError(f"clock_mode must be 'lockstep' or 'realtime', got {clock_mode!r}")
        self.realtime = clock_mode == "realtime"
        self.controller = controller
        self.machine = machine
        self.recorder = recorder
        self.scene = scene
        self.services = services
        self.stop = stop
        self.max_sim_time_s = max_sim_time_s
        self.period_s = controller.dt
        self.timing = timing or LoopTiming()
        self.priority = realtime_priority if self.realtime else None
        self.observers = tuple(observers)

    # --- the loop -----------------------------------------------------------------------------------
    def run(self) -> None:
        """Run the task until it ends or `max_sim_time_s` passes. Raises `Interrupted` on a stop
        request and `ServiceLost` when a service disappears (the caller halts the arms)."""
        clock, timing, machine, ctl = time.perf_counter, self.timing, self.machine, self.controller
        loop_start = clock()
        machine.start()
        t_end = ctl.now + self.max_sim_time_s
        deadline = last_tick = clock()
        try:
            with _switch_interval(self.period_s / 20 if self.realtime else None), \
                    fifo_priority(self.priority, self._warn):
                while machine.end is None and ctl.now < t_end:
                    t0 = clock()
                    timing.tick_wall_s.append(t0 - last_tick)
                    last_tick = t0
                    self.check_faults()
                    self.recorder.set_time(ctl.ticks, ctl.now)
                    ts = clock()
                    if self.realtime:
                        self._skill_beside_tick()
                    else:
                        self._skill_in_lockstep()
                    if machine.end is not None:
                        break
                    te = clock()
                    ctl.update()
                    t1 = clock()
                    if self.scene is not None:
                        self.scene.tick(ctl)
                    t2 = clock()
                    ctl.step_plant()
                    t3 = clock()
                    ctl.read()
                    for observe in self.observers:
                        observe(ctl.now, machine.busy)
                    t4 = clock()
                    timing.skill_s.append(te - ts)
                    timing.control_s.append((ts - t0) + (t1 - te) + (t4 - t3))
                    timing.record_s.append(t2 - t1)
                    timing.plant_s.append(t3 - t2)
                    if self.realtime:
                        deadline = _sleep_until(deadline + self.period_s)
        finally:
            timing.loop_wall_s = clock() - loop_start
            timing.setpoints_sent = ctl.setpoints_sent

    def _warn(self, text: str) -> None:
        print(f"warning: {text}", file=sys.stderr)
        self.recorder.event(text, "WARN")

    def _skill_in_lockstep(self) -> None:
        """Resume the skill and wait for its step, waking every period to check faults and timeouts."""
        machine = self.machine
        machine.begin_tick()
        while not machine.wait(self.period_s):
            self.timing.waits += 1
            self.controller.serve_requests()
            self.check_faults()
            machine.check_computation()
        machine.end_tick()

    def _skill_beside_tick(self) -> None:
        """Settle the last step if it ended and start the next; a step still computing keeps going."""
        machine = self.machine
        self.controller.serve_requests()
        if machine.busy:
            self.timing.waits += 1
            machine.check_computation()
            return
        machine.end_tick()
        machine.begin_tick()

    def check_faults(self) -> None:
        if self.stop.requested:
            raise Interrupted
        lost = self.services.lost()
        if lost:
            doing = self.machine.activity()
            raise ServiceLost(f"lost the {' and '.join(lost)} service{'s' if len(lost) > 1 else ''} "
                              f"(liveliness token gone) at t = {self.controller.now:.3f} s"
                              + (f" while the skill was computing {doing}" if doing else "") + "; arms halted")


@contextmanager
def _switch_interval(seconds: float | None):
    """In real time, make the interpreter hand the lock to the control thread within `seconds` of its
    asking (Python's default is 5 ms: a skill's pure-Python computation would delay ticks that long)."""
    if seconds is None:
        yield
        return
    previous = sys.getswitchinterval()
    sys.setswitchinterval(min(previous, seconds))
    try:
        yield
    finally:
        sys.setswitchinterval(previous)


def halt(controller: Controller, recorder: Recorder, scene: SceneLogger | None, stop: StopFlag,
         realtime: bool, priority: int | None = None) -> None:
    """Bring both arms to rest through the trajectory generator (never a jump), recording as we go.
    Ticks `HALT_S` of robot time, paced by the wall clock in real time (at the loop's `priority`, as the
    loop; a refusal was said when the loop started); a second stop signal cuts it short."""
    controller.halt()
    t_stop = controller.now + HALT_S
    deadline = time.perf_counter()
    with fifo_priority(priority if realtime else None, lambda _: None):
        while controller.now < t_stop and not stop.skip_halt:
            recorder.set_time(controller.ticks, controller.now)
            controller.update()
            if scene is not None:
                scene.tick(controller)
            controller.step_plant()
            controller.read()
            if realtime:
                deadline = _sleep_until(deadline + controller.dt)


def _sleep_until(deadline: float) -> float:
    """Sleep to the next period's start; a tick that overran starts the next one at once."""
    now = time.perf_counter()
    if deadline > now:
        time.sleep(deadline - now)
        return deadline
    return now
