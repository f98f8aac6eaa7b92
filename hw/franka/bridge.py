"""One arm's bridge: the Zenoh side of a driver, ticked by the bridge's control loop.

Every tick (`step`, on the control thread): read the driver, take the set points that came since the
last tick through the watchdog, send the driver its target, publish the arm's state. Between ticks a
set point is applied as soon as it arrives (`apply_arrivals`: through the watchdog to the driver, then
the state is published again, the same tick's reading with the new `applied_seq`), so a set point waits
for no tick: the runtime sees it applied one Zenoh round trip after sending it. Zenoh's callbacks only
queue what arrives and wake the control thread; recovery and info queries are answered on the control
thread too, so the driver and the watchdog are only ever touched by that thread."""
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

_INBOX = 64  # set points kept between two ticks (the runtime sends one per tick)
# A stopped user stop (the e-stop button) must be released by a person; recovery never overrides it.
_UNRECOVERABLE_MODES = ("UserStopped",)


class ArmBridge:
    def __init__(self, arm: str, driver: ArmDriver, info: DriverInfo, watchdog: Watchdog,
                 session: zenoh.Session, keys: BridgeKeys, reply_timeout_s: float = 5.0,
                 wake: threading.Event | None = None) -> None:
        """`wake` is set whenever a set point arrives (one event for every bridge of a loop)."""
        self.arm = arm
        self.wake = wake or threading.Event()
        self.driver = driver
        self.info = info
        self.watchdog = watchdog
        self._reply_timeout_s = reply_timeout_s
        self._inbox: deque[bytes] = deque(maxlen=_INBOX)
        self._gripper: deque[bytes] = deque(maxlen=1)
        self._gripper_seq = -1
        self._requests: LoopCalls[dict] = LoopCalls()  # the queries, answered on the control thread
        self._runtime_tokens: set[str] = set()
        self.ticks = 0
        self.malformed = 0
        self.reading: Reading = driver.read()
        self._publisher = session.declare_publisher(keys.state(arm))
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
        self._inbox.append(sample.payload.to_bytes())
        self.wake.set()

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
        """One tick: read, filter the set points, command, publish."""
        wd = self.watchdog
        try:
            self.reading = self.driver.read()
            if self.reading.errors and not set(self.reading.errors) <= set(wd.faults):
                wd.fault(self.reading.errors, f"the robot reports {', '.join(self.reading.errors)}", self.reading.q)
        except DriverFault as fault:
            wd.fault(fault.names, fault.detail, self.reading.q)
        wd.runtime_alive = bool(self._runtime_tokens)
        self._take_setpoints()
        self._take_gripper()
        self._command()
        self._publish()
        self._requests.serve()
        self.ticks += 1

    def apply_arrivals(self) -> None:
        """Between ticks: apply the set points that arrived since (on the tick's reading), publish the
        state again with them applied. Nothing to do when none came."""
        if not self._inbox:
            return
        if self._take_setpoints():
            self._command()
            self._publish()

    def _take_setpoints(self) -> bool:
        """Offer the queued set points to the watchdog; True when one was taken (or one faulted the arm)."""
        wd, now, q = self.watchdog, self.reading.time, self.reading.q
        seq, faults = wd.applied_seq, wd.faults
        while self._inbox:
            try:
                wd.offer(Setpoint.decode(self._inbox.popleft()), now, q)
            except CodecError:
                self.malformed += 1
        return wd.applied_seq != seq or wd.faults != faults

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
        self._publisher.undeclare()
        self.driver.stop()


class Pacer(Protocol):
    def remaining(self) -> float:
        """Seconds of wall time until the next tick is due (<= 0: due now)."""

    def advance(self) -> None:
        """The tick starts now."""


def run(bridges: Sequence[ArmBridge], pace: Pacer, stop: threading.Event,
        between: Callable[[], None] = lambda: None) -> None:
    """The bridges' control loop until `stop`: step every arm, apply set points as they arrive until the
    next tick is due, then run `between` (the twin renders and steps its plant there, with the set points
    just applied, so that the bridge is idle, and a set point is applied at once, while the runtime
    answers a state). The bridges share one wake event."""
    wake = bridges[0].wake if bridges else threading.Event()
    assert all(b.wake is wake for b in bridges), "the bridges of one loop share one wake event"
    while not stop.is_set():
        pace.advance()
        for bridge in bridges:
            bridge.step()
        while (left := pace.remaining()) > 0 and not stop.is_set():
            if wake.wait(left):
                wake.clear()
                for bridge in bridges:
                    bridge.apply_arrivals()
        between()
