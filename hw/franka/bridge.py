"""One arm's bridge: the Zenoh side of a driver, ticked by the bridge's control loop.

Every tick (`step`, on the control thread): read the driver, send it the watchdog's target, publish the
arm's state. A set point is applied the moment it arrives, on the Zenoh thread that delivers it
(`_on_setpoint`: through the watchdog to the driver, then the state is published again, the tick's
reading with the new `applied_seq`), so a set point waits for no tick and no thread hand-off: the runtime
sees it applied one Zenoh round trip after sending it. The driver and the watchdog are touched under the
bridge's lock only, by the tick and by that callback; a set point that arrives during a tick waits for it.
Gripper requests, recovery and info queries are served at the next tick, on the control thread."""
from __future__ import annotations

import threading
from collections import deque
from collections.abc import Callable, Sequence
from typing import Any, Protocol

import zenoh

from hw.franka.driver import ArmDriver, DriverFault, DriverInfo, Reading
from hw.franka.keys import BridgeKeys
from hw.franka.messages import ArmReport, GripperRequest, Setpoint, encode_reply
from hw.franka.watchdog import Watchdog
from hw.loop_calls import LoopCalls
from transport.codec import CodecError
from transport.rpc import encode_error
from transport.zenoh_config import control_publisher

# A stopped user stop (the e-stop button) must be released by a person; recovery never overrides it.
_UNRECOVERABLE_MODES = ("UserStopped",)


class ArmBridge:
    def __init__(self, arm: str, driver: ArmDriver, info: DriverInfo, watchdog: Watchdog,
                 session: zenoh.Session, keys: BridgeKeys, reply_timeout_s: float = 5.0) -> None:
        self.arm = arm
        self._lock = threading.Lock()
        self.driver = driver
        self.info = info
        self.watchdog = watchdog
        self._reply_timeout_s = reply_timeout_s
        self._closed = False
        self._gripper: deque[bytes] = deque(maxlen=1)
        self._gripper_seq = -1
        self._requests: LoopCalls[dict] = LoopCalls()  # the queries, answered on the control thread
        self._runtime_tokens: set[str] = set()
        self.ticks = 0
        self.malformed = 0
        self.reading: Reading = driver.read()
        self._publisher = control_publisher(session, keys.state(arm))
        self._subscribers = [
            session.declare_subscriber(keys.setpoint(arm), self._on_setpoint),
            session.declare_subscriber(keys.gripper(arm), lambda s: self._gripper.append(s.payload.to_bytes())),
            session.liveliness().declare_subscriber(keys.runtime_alive, self._on_runtime, history=True),
        ]
        self._queryables = [
            session.declare_queryable(keys.recover(arm), self._query(self._recover), complete=True),
            session.declare_queryable(keys.info(arm), self._query(self._info), complete=True),
        ]
        self._token = session.liveliness().declare_token(keys.alive(arm))

    # -- Zenoh callbacks (Zenoh's threads) ----------------------------------------------------------
    def _on_setpoint(self, sample: zenoh.Sample) -> None:
        """Apply a set point at once (on the tick's reading) and publish the state with it applied."""
        try:
            setpoint = Setpoint.decode(sample.payload.to_bytes())
        except CodecError:
            setpoint = None
        with self._lock:
            if self._closed:
                return
            if setpoint is None:
                self.malformed += 1
                return
            wd = self.watchdog
            seq, faults = wd.applied_seq, wd.faults
            wd.offer(setpoint, self.reading.time, self.reading.q)
            if wd.applied_seq != seq or wd.faults != faults:
                self._command()
                self._publish()

    def _on_runtime(self, sample: zenoh.Sample) -> None:
        if sample.kind == zenoh.SampleKind.PUT:
            self._runtime_tokens.add(str(sample.key_expr))
        else:
            self._runtime_tokens.discard(str(sample.key_expr))

    def _query(self, handler: Callable[[], dict]) -> Callable[[zenoh.Query], None]:
        def on_query(query: zenoh.Query) -> None:
            done = self._requests.submit(handler)
            with query:
                try:
                    query.reply(query.key_expr, encode_reply(done.result(timeout=self._reply_timeout_s)))
                except Exception as error:  # noqa: BLE001 - the asker gets the problem, the bridge goes on
                    query.reply_err(encode_error("", f"{type(error).__name__}: {error}"))
        return on_query

    # -- the control thread ---------------------------------------------------------------------------
    def step(self) -> None:
        """One tick: read, command, publish, serve the gripper and the queries."""
        with self._lock:
            self._step()

    def _step(self) -> None:
        wd = self.watchdog
        try:
            self.reading = self.driver.read()
            if self.reading.errors and not set(self.reading.errors) <= set(wd.faults):
                wd.fault(self.reading.errors, f"the robot reports {', '.join(self.reading.errors)}", self.reading.q)
        except DriverFault as fault:
            wd.fault(fault.names, fault.detail, self.reading.q)
        wd.runtime_alive = bool(self._runtime_tokens)
        self._take_gripper()
        self._command()
        self._publish()
        self._requests.serve()
        self.ticks += 1

    def _command(self) -> None:
        wd, now, q = self.watchdog, self.reading.time, self.reading.q
        target = wd.target(now, q)
        try:
            self.driver.command(target.q, target.dq)
        except DriverFault as fault:
            wd.fault(fault.names, fault.detail, q)

    def _take_gripper(self) -> None:
        try:
            request = GripperRequest.decode(self._gripper.pop())
        except IndexError:
            return
        except CodecError:
            self.malformed += 1
            return
        if request.seq > self._gripper_seq and not self.watchdog.faults:
            self._gripper_seq = request.seq
            self.driver.gripper(request.width, request.speed, request.max_force)

    def _publish(self) -> None:
        r, wd = self.reading, self.watchdog
        self._publisher.put(ArmReport(
            arm=self.arm, tick=self.ticks, time=r.time, q=r.q, dq=r.dq, tau_ext=r.tau_ext,
            gripper_width=r.gripper_width, gripper_speed=r.gripper_speed, applied_seq=wd.applied_seq,
            command_age_s=wd.command_age(r.time), stale=wd.holding(r.time), faults=wd.faults,
            fault_detail=wd.fault_detail, mode=r.mode).encode())

    def _recover(self) -> dict[str, Any]:
        """Explicit recovery: refused in a mode a person must clear; else the driver recovers and the arm
        holds where it is until the runtime streams again."""
        mode = self.reading.mode
        if mode in _UNRECOVERABLE_MODES:
            return {"ok": False, "mode": mode, "faults": list(self.watchdog.faults),
                    "detail": f"the robot is in {mode}: release the user stop first"}
        cleared = list(self.watchdog.faults)
        self.driver.recover()
        self.reading = self.driver.read()
        self.watchdog.recover(self.reading.q)
        return {"ok": True, "mode": self.reading.mode, "faults": [], "cleared": cleared, "detail": ""}

    def _info(self) -> dict[str, Any]:
        rate = self.driver.control_success_rate()
        return {"arm": self.arm, "driver": self.info.driver, "library_version": self.info.library_version,
                "robot_version": self.info.robot_version, "host": self.info.host, "mode": self.reading.mode,
                "control_success_rate": rate, "faults": list(self.watchdog.faults), "time": self.reading.time,
                "q": [float(v) for v in self.reading.q], "dropped": dict(self.watchdog.dropped),
                "malformed": self.malformed}

    def close(self) -> None:
        """Leave the bus (the token first, so the runtime sees the arm go), then stop the arm."""
        self._token.undeclare()
        for entity in (*self._queryables, *self._subscribers):
            entity.undeclare()
        with self._lock:
            self._closed = True
            self._publisher.undeclare()
            self.driver.stop()


class Pacer(Protocol):
    def remaining(self) -> float:
        """Seconds of wall time until the next tick is due (<= 0: due now)."""

    def advance(self) -> None:
        """The tick starts now."""


def run(bridges: Sequence[ArmBridge], pace: Pacer, stop: threading.Event,
        between: Callable[[], None] = lambda: None) -> None:
    """The bridges' control loop until `stop`: step every arm, wait for the next tick (set points are
    applied meanwhile, as they arrive), then run `between` (the twin renders and steps its plant there,
    with the set points just applied). `between` runs beside the set points' callbacks, so it must not
    touch a bridge's driver: the twin's drivers keep their targets for it (hw/franka/twin.py)."""
    while not stop.is_set():
        pace.advance()
        for bridge in bridges:
            bridge.step()
        while (left := pace.remaining()) > 0 and not stop.is_set():
            stop.wait(left)
        between()
