"""`FrankaBackend`: the runtime's side of the robot bridges, over Zenoh only (no libfranka here).

Each tick the controller's set point goes out stamped with the robot time of the newest state and the
command timeout as its time-to-live; each bridge publishes its arm's state every tick, which `read()`
returns. An arm whose bridge disappears (liveliness token gone, or 1 s without a state) or that reports
a fault raises `ArmLost` / `ArmFault` from its next `read()`, once: the episode then ends with a verdict
naming the arm, and the controller halts the other arm. The runtime's own token tells the bridges it
lives; without it they hold their arms. `time()` is the first arm's robot clock, from `start()`.

`backend.franka.launch: twin` starts the sim twin (hw/franka/twin.py) as a child process first."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
import uuid
from pathlib import Path

import numpy as np
import zenoh

from hw.backend import ArmFault, ArmLost, Backend
from hw.child_process import dies_with_parent, stop_children
from hw.franka.cameras import CameraSource, TwinCamera
from hw.franka.keys import BridgeKeys
from hw.franka.messages import ArmReport, GripperRequest, Setpoint
from hw.franka.spec import BridgeSpec
from hw.panda import limits
from hw.types import ArmHealth, ArmState, ContactReading, Frame, GripperCommand, JointCommand
from transport.rpc import Client
from transport.zenoh_config import client_config, control_publisher

SILENT_S = 1.0  # a bridge that published no state for this long is lost (a camera render takes ~0.1 s)
_PROJECT_ROOT = Path(__file__).resolve().parents[2]


class BridgeStartError(RuntimeError):
    """The bridges could not be reached or started; the message names the arm and what to do."""


class FrankaBackend(Backend):
    def __init__(self, spec: BridgeSpec) -> None:
        self.spec = spec
        self.arms = spec.arm_names
        self._keys = BridgeKeys(spec.franka.prefix)
        self._period = 1.0 / spec.control.rate_hz
        self._session_id = uuid.uuid4().hex[:12]
        self._seq = dict.fromkeys(self.arms, -1)
        self._gripper_seq = -1
        self._reports: dict[str, ArmReport] = {}
        self._heard: dict[str, float] = {}  # arm -> time.monotonic() of its last state
        self._alive: set[str] = set()
        self._raised: set[str] = set()  # arms whose loss or fault was raised already
        self._changed = threading.Condition()
        self._tick_seen = -1
        self._t0 = 0.0
        self._session: zenoh.Session | None = None
        self._entities: list = []
        self._setpoints: dict[str, zenoh.Publisher] = {}
        self._token = None
        self._child: subprocess.Popen | None = None
        self._child_dir: Path | None = None
        self._cameras: dict[str, CameraSource] = {}
        self._started = self._closed = False

    # -- lifecycle -------------------------------------------------------------------------------------
    def start(self) -> None:
        """Connect to the bridges (spawning the twin when `launch: twin`); a start that fails closes what it
        opened (a Zenoh session left with its callbacks would keep the process from exiting)."""
        if self._closed:
            raise RuntimeError("FrankaBackend.start(): the backend was closed")
        try:
            self._connect()
        except BaseException:
            self.close()
            raise

    def _connect(self) -> None:
        franka = self.spec.franka
        self._session = zenoh.open(client_config([self.spec.endpoint(arm) for arm in self.arms]))
        for arm in self.arms:
            self._entities.append(self._session.declare_subscriber(self._keys.state(arm), self._on_state))
            self._setpoints[arm] = control_publisher(self._session, self._keys.setpoint(arm))
            self._entities.append(self._setpoints[arm])
        self._entities.append(self._session.liveliness().declare_subscriber(
            self._keys.all_alive, self._on_alive, history=True))
        if franka.launch == "twin":
            self._spawn_twin()
            self._wait(lambda: set(self.arms) <= self._alive, franka.startup_timeout_s, self._twin_missing)
        else:
            self._wait(lambda: set(self.arms) <= self._alive, franka.connect_timeout_s, self._bridges_missing)
        self._token = self._session.liveliness().declare_token(self._keys.runtime_alive)
        self._wait(lambda: set(self.arms) <= set(self._reports), franka.connect_timeout_s,
                   lambda: f"no state from the bridges of {sorted(set(self.arms) - set(self._reports))}")
        faulted = {arm: r.faults for arm, r in self._reports.items() if r.faults}
        if faulted:
            raise ArmFault(*next(iter(faulted.items())), "arms faulted before the episode: " + "; ".join(
                f"{arm}: {', '.join(f)}" for arm, f in faulted.items()) + self._recover_hint(next(iter(faulted))))
        self._t0 = self._reports[self.arms[0]].time
        self._cameras = self._make_cameras()
        self._started = True

    def _make_cameras(self) -> dict[str, CameraSource]:
        if self.spec.franka.launch == "twin":
            client = Client(self._session)
            return {c.name: TwinCamera(client, self._keys, c.name, self.spec.franka.request_timeout_s)
                    for c in self.spec.scene.cameras}
        from hw.franka.realsense import RealSenseCamera

        return {name: RealSenseCamera.open(name, cam) for name, cam in self.spec.franka.cameras.items()}

    def close(self) -> None:
        if self._closed:
            return
        self._closed, self._started = True, False
        for camera in self._cameras.values():
            camera.close()
        if self._session is not None:
            if self._token is not None:
                self._token.undeclare()
            for entity in self._entities:
                entity.undeclare()
            self._session.close()
        self._stop_twin()

    # -- Zenoh callbacks -------------------------------------------------------------------------------
    def _on_state(self, sample: zenoh.Sample) -> None:
        report = ArmReport.decode(sample.payload.to_bytes())
        with self._changed:
            self._reports[report.arm] = report
            self._heard[report.arm] = time.monotonic()
            self._changed.notify_all()

    def _on_alive(self, sample: zenoh.Sample) -> None:
        arm = self._keys.arm_of(str(sample.key_expr))
        with self._changed:
            if sample.kind == zenoh.SampleKind.PUT:
                self._alive.add(arm)
            else:
                self._alive.discard(arm)
            self._changed.notify_all()

    def _wait(self, ready, timeout: float, why) -> None:
        deadline = time.monotonic() + timeout
        with self._changed:
            while not ready():
                if self._child is not None and self._child.poll() is not None:
                    raise BridgeStartError(f"the robot twin exited with code {self._child.returncode} while "
                                           f"starting; its log:\n{self._twin_log()}")
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    raise BridgeStartError(why())
                self._changed.wait(min(remaining, 0.1))

    def _bridges_missing(self) -> str:
        missing = [a for a in self.arms if a not in self._alive]
        return ("no live robot bridge for " + ", ".join(
            f"arm '{a}' at {self.spec.endpoint(a)} (token {self._keys.alive(a)})" for a in missing)
            + f" within {self.spec.franka.connect_timeout_s:g} s; start it on its robot PC with "
            f"`runtime serve robot robot.yaml --arm {missing[0]}`, or set backend.franka.launch: twin")

    def _twin_missing(self) -> str:
        return (f"the robot twin showed no token for {sorted(set(self.arms) - self._alive)} within "
                f"{self.spec.franka.startup_timeout_s:g} s (backend.franka.startup_timeout_s); its log:\n"
                f"{self._twin_log()}")

    # -- the twin child --------------------------------------------------------------------------------
    def _spawn_twin(self) -> None:
        self._child_dir = Path(tempfile.mkdtemp(prefix="biassemble-twin-"))
        spec_path = self._child_dir / "spec.json"
        spec_path.write_text(self.spec.model_dump_json())
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(_PROJECT_ROOT), env.get("PYTHONPATH")]))
        with open(self._child_dir / "twin.log", "wb") as log:
            self._child = subprocess.Popen(
                [sys.executable, "-m", "hw.franka.serve", str(spec_path)], stdout=log, stderr=subprocess.STDOUT,
                env=env, cwd=Path.cwd(), preexec_fn=dies_with_parent())

    def _twin_log(self, lines: int = 15) -> str:
        try:
            text = (self._child_dir / "twin.log").read_text(errors="replace")
        except (OSError, TypeError):
            return "(no log)"
        return "\n".join(text.splitlines()[-lines:])

    def _stop_twin(self) -> None:
        """Stop the twin; its folder (spec and log) is removed when it exited cleanly, kept otherwise."""
        child, self._child = self._child, None
        if child is None:
            return
        if stop_children({"twin": child}) == {"twin": 0} and self._child_dir is not None:
            shutil.rmtree(self._child_dir, ignore_errors=True)

    # -- reads -----------------------------------------------------------------------------------------
    def _report(self, arm: str) -> ArmReport:
        """The arm's newest state, after raising (once) its loss or fault."""
        if not self._started:
            raise RuntimeError("FrankaBackend: call start() before reading or commanding the robot")
        if arm not in self._seq:
            raise KeyError(f"unknown arm '{arm}' (the robot has {list(self.arms)})")
        with self._changed:
            report = self._reports[arm]
            silent = time.monotonic() - self._heard[arm]
            lost = arm not in self._alive
        if arm in self._raised:
            return report
        if lost or silent > SILENT_S:
            self._raised.add(arm)
            why = "liveliness token gone" if lost else f"no state for {silent:.2f} s"
            raise ArmLost(arm, ("bridge_lost",), f"lost the robot bridge of arm '{arm}' ({why}) at t = "
                          f"{self.time():.3f} s; arms halted")
        if report.faults:
            self._raised.add(arm)
            raise ArmFault(arm, report.faults, f"arm '{arm}' faulted: {', '.join(report.faults)}"
                           + (f" ({report.fault_detail})" if report.fault_detail else "")
                           + f" at t = {self.time():.3f} s; arms halted" + self._recover_hint(arm))
        return report

    def _recover_hint(self, arm: str) -> str:
        return f"; nothing recovers by itself: `runtime robot recover robot.yaml --arm {arm}`"

    def read(self, arm: str) -> ArmState:
        r = self._report(arm)
        return ArmState(q=r.q, dq=r.dq, gripper_width=r.gripper_width, gripper_speed=r.gripper_speed,
                        contact=ContactReading.known(r.tau_ext, None))

    def health(self, arm: str) -> ArmHealth:
        r = self._report(arm)
        return ArmHealth(stale=r.stale, command_age_s=np.inf if r.command_age_s is None else r.command_age_s)

    def time(self) -> float:
        report = self._reports.get(self.arms[0])
        return 0.0 if report is None else report.time - self._t0

    def wait_tick(self) -> None:
        """Wait for the first arm's next state, so the loop ticks with the robot (a twin slower than real
        time slows the runtime with it); a bridge silent for `SILENT_S` is found lost by the next read."""
        if not self._started:
            raise RuntimeError("FrankaBackend.wait_tick(): call start() first")
        first = self.arms[0]
        with self._changed:
            self._changed.wait_for(lambda: self._reports[first].tick > self._tick_seen, timeout=SILENT_S)
            self._tick_seen = self._reports[first].tick

    # -- commands --------------------------------------------------------------------------------------
    def command(self, arm: str, cmd: JointCommand) -> None:
        report = self._report(arm)
        q, dq = np.asarray(cmd.q, dtype=float), np.asarray(cmd.dq, dtype=float)
        if q.shape != (7,) or dq.shape != (7,) or not (np.isfinite(q).all() and np.isfinite(dq).all()):
            raise ValueError(f"arm '{arm}': a joint command needs finite q and dq of shape (7,), got {q!r}, {dq!r}")
        if arm in self._raised:
            return  # a lost or faulted arm takes nothing until it is recovered
        self._seq[arm] += 1
        self._setpoints[arm].put(Setpoint(
            self._session_id, self._seq[arm], q, dq, report.time, self.spec.control.command_timeout_s).encode())

    def gripper(self, arm: str, cmd: GripperCommand) -> None:
        self._report(arm)
        if not 0.0 < cmd.max_force <= limits.GRIPPER_FORCE_MAX:
            raise ValueError(
                f"arm '{arm}': gripper max_force {cmd.max_force} N must be in (0, {limits.GRIPPER_FORCE_MAX}]")
        if not 0.0 <= cmd.width <= limits.GRIPPER_WIDTH_MAX:
            raise ValueError(f"arm '{arm}': gripper width {cmd.width} m must be in [0, {limits.GRIPPER_WIDTH_MAX}]")
        if arm in self._raised:
            return
        self._gripper_seq += 1
        self._session.put(self._keys.gripper(arm), GripperRequest(
            self._gripper_seq, float(cmd.width), float(cmd.max_force), self.spec.control.gripper.speed_mps).encode())

    # -- cameras ---------------------------------------------------------------------------------------
    def cameras(self) -> tuple[str, ...]:
        return tuple(self._cameras)

    def frame(self, camera: str) -> Frame:
        try:
            source = self._cameras[camera]
        except KeyError:
            raise KeyError(f"unknown camera '{camera}' (the robot has {list(self._cameras)})") from None
        return source.frame()


