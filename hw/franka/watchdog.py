"""The bridge's watchdog: which set point the arm tracks this tick, or that it holds.

Same semantics as the sim backend's: a set point older than the command timeout (or the runtime's
liveliness gone) makes the arm hold where it was measured at that moment, `stale` until a fresh set
point comes. On top of that, what only a bridge sees:
- a set point out of order (its `seq` not above the last one) or past its time-to-live is dropped;
- a set point outside the position range, above the velocity limit, or farther than `max_jump_rad` from
  the set point before it (also across a hold: the runtime's trajectory resumes where it stopped, and the
  pull towards it is the tracking error the arm had; from the measured position for a new runtime or
  after a recovery) is refused with a fault by name (`position_limit`, `velocity_limit`, `jump`);
- a fault (those, or a reflex the driver reports) latches: the arm holds and every set point is dropped
  until `recover()`, which only an explicit request calls.
A new runtime (another `session`) takes over the stream only while the arm is holding.

Everything runs on the bridge's control thread; times are the robot's clock, passed in."""
from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np

from hw.franka.messages import Setpoint

# A fault's description travels in every state the bridge publishes: long enough for the reflexes' own
# words, bounded whatever a driver raises.
MAX_DETAIL_CHARS = 2000


@dataclass(frozen=True)
class Guards:
    q_min: np.ndarray
    q_max: np.ndarray
    dq_max: np.ndarray
    max_jump_rad: float
    command_timeout_s: float


@dataclass(frozen=True)
class Target:
    """What the arm's impedance loop tracks this tick."""

    q: np.ndarray
    dq: np.ndarray
    holding: bool


class Watchdog:
    def __init__(self, guards: Guards) -> None:
        self.guards = guards
        self.runtime_alive = False
        self.faults: tuple[str, ...] = ()
        self.fault_detail = ""
        self.dropped: Counter[str] = Counter()  # why set points were dropped: out_of_order, late, faulted, busy
        self._session = ""
        self._last_seq = -1
        self._applied: Setpoint | None = None
        self._last_q: np.ndarray | None = None  # the last set point taken: where the stream goes on from
        self._hold_q: np.ndarray | None = None

    # -- the stream ---------------------------------------------------------------------------------
    def offer(self, sp: Setpoint, now: float, q_measured: np.ndarray) -> str | None:
        """Take `sp` for the coming ticks, or say why not ('out_of_order', 'late', 'busy', 'faulted' or
        the fault it raised)."""
        if self.faults:
            return self._drop("faulted")
        if sp.session != self._session:
            if not self.holding(now):
                return self._drop("busy")  # another runtime streams to this arm
            self._session, self._last_seq, self._last_q = sp.session, -1, None
        if sp.seq <= self._last_seq:
            return self._drop("out_of_order")
        self._last_seq = sp.seq
        age = now - sp.stamp
        if not -sp.ttl_s <= age <= min(sp.ttl_s, self.guards.command_timeout_s):
            return self._drop("late")
        problem = self._guard(sp, q_measured if self._last_q is None else self._last_q)
        if problem is not None:
            self.fault((problem[0],), problem[1], q_measured)
            return problem[0]
        self._applied, self._last_q = sp, sp.q
        self._hold_q = None
        return None

    def _guard(self, sp: Setpoint, q_from: np.ndarray) -> tuple[str, str] | None:
        g = self.guards
        outside = np.flatnonzero((sp.q < g.q_min) | (sp.q > g.q_max))
        if outside.size:
            i = int(outside[0])
            return "position_limit", (f"set point {sp.seq}: joint {i + 1} = {sp.q[i]:.4f} rad is outside "
                                      f"[{g.q_min[i]:.4f}, {g.q_max[i]:.4f}]")
        fast = np.flatnonzero(np.abs(sp.dq) > g.dq_max * (1 + 1e-6))
        if fast.size:
            i = int(fast[0])
            return "velocity_limit", f"set point {sp.seq}: joint {i + 1} at {sp.dq[i]:.3f} rad/s > {g.dq_max[i]:.3f}"
        jump = np.abs(sp.q - q_from)
        if jump.max() > g.max_jump_rad:
            i = int(jump.argmax())
            return "jump", (f"set point {sp.seq}: joint {i + 1} jumps {jump[i]:.4f} rad (at most {g.max_jump_rad:g})")
        return None

    def _drop(self, why: str) -> str:
        self.dropped[why] += 1
        return why

    # -- per tick -----------------------------------------------------------------------------------
    def target(self, now: float, q_measured: np.ndarray) -> Target:
        """The set point to track at robot time `now`, or a hold of where the arm was when it began."""
        if not self.holding(now):
            assert self._applied is not None
            return Target(self._applied.q, self._applied.dq, holding=False)
        if self._hold_q is None:
            self._hold_q = np.array(q_measured, dtype=float)
        return Target(self._hold_q, np.zeros_like(self._hold_q), holding=True)

    def holding(self, now: float) -> bool:
        sp = self._applied
        return (bool(self.faults) or not self.runtime_alive or sp is None
                or now - sp.stamp > min(sp.ttl_s, self.guards.command_timeout_s))

    def command_age(self, now: float) -> float | None:
        return None if self._applied is None else now - self._applied.stamp

    @property
    def applied_seq(self) -> int:
        return -1 if self._applied is None else self._applied.seq

    # -- faults -------------------------------------------------------------------------------------
    def fault(self, names: tuple[str, ...], detail: str, q_measured: np.ndarray) -> None:
        """Latch `names` (a guard's, or the reflexes the driver reported): hold where the arm is."""
        self.faults = tuple(dict.fromkeys(self.faults + names))
        if detail not in self.fault_detail:  # a driver raises the same fault at every tick until recovery
            self.fault_detail = "; ".join(filter(None, [self.fault_detail, detail]))[:MAX_DETAIL_CHARS]
        self._applied = self._last_q = None
        self._hold_q = np.array(q_measured, dtype=float)

    def recover(self, q_measured: np.ndarray) -> None:
        """Clear the faults (the caller has recovered the robot): hold here until a fresh set point."""
        self.faults, self.fault_detail = (), ""
        self._applied = self._last_q = None
        self._hold_q = np.array(q_measured, dtype=float)
