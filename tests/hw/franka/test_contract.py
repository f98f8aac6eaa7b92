"""One contract for `hw.Backend`, run over the sim backend, over `FrankaBackend` + the sim twin bridge (the
real Zenoh path, a real bridge process) and over `FrankaBackend` + one franky bridge process per arm
against franky-sim (libfranka 0.21 speaking the FR3's FCI protocol to MuJoCo, from its own cached venv).
The part at the end checks what only a bridge does, over the twin and the franky bridges: sequence and
time-to-live filtering, the guards, faults and their explicit recovery."""
from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest

from hw.backend import ArmFault, Backend
from hw.config import LimitsConfig
from hw.franka.backend import FrankaBackend
from hw.franka.cli import ask, recover
from hw.franka.keys import BridgeKeys
from hw.franka.messages import Setpoint
from hw.sim.backend import SimBackend
from hw.types import GripperCommand, JointCommand
from runtime.trajectory import JointTrajectory
from tests.hw.franka.conftest import franka_config

CFG = franka_config()
TIMEOUT = CFG.controller.command_timeout_s
DT = 1.0 / CFG.controller.rate_hz


@pytest.fixture(scope="module", params=["sim", "twin", "franky"])
def backend(request) -> Iterator[Backend]:
    if request.param == "sim":
        robot: Backend = SimBackend(CFG.backend.sim, CFG.arms, CFG.controller, CFG.scene)
    else:
        robot = FrankaBackend(request.getfixturevalue(request.param).spec)
    robot.start()
    yield robot
    robot.close()
    robot.close()  # close() twice is fine


def hold(robot: Backend, seconds: float, q: dict[str, np.ndarray] | None = None) -> float:
    """Hold the arms at `q` for `seconds`; the robot time of the state the last set points were sent on."""
    q = q or {a: robot.read(a).q.copy() for a in robot.arms}
    t_end = sent = robot.time() + seconds
    while robot.time() < t_end:
        sent = robot.time()
        for arm in robot.arms:
            robot.command(arm, JointCommand(q[arm], np.zeros(7)))
        robot.wait_tick()
    return sent


def follow(robot: Backend, arm: str, goal: np.ndarray) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Track a ruckig trajectory of `arm` to `goal` (the others hold); the gap between the set point and
    the measured position at each tick, and where the others were."""
    others = {a: robot.read(a).q.copy() for a in robot.arms}
    traj = JointTrajectory(DT, LimitsConfig(), others[arm])
    traj.move_to(goal, speed=0.5)
    gaps, last = [], traj.q.copy()
    while not traj.finished:
        traj.step()
        robot.command(arm, JointCommand(traj.q, traj.dq))
        for other in robot.arms:
            if other != arm:
                robot.command(other, JointCommand(others[other], np.zeros(7)))
        robot.wait_tick()
        gaps.append(float(np.abs(robot.read(arm).q - last).max()))
        last = traj.q.copy()
    others[arm] = goal
    hold(robot, 0.3, others)
    # Settle (a loaded machine can delay a few set points past their timeout) to within 0.01 rad: joint 7's
    # stiffness of 50 N m/rad against franky-sim's static friction leaves ~5 mrad, as a real Panda would. Done
    # here, before any assertion, so that an arm left lagging does not fault the next test's first set point.
    for _ in range(10):
        if np.abs(robot.read(arm).q - goal).max() < 1e-2:
            break
        hold(robot, 0.1, others)
    return np.array(gaps), others


def test_the_state_after_start_is_q0(backend):
    for arm_cfg in CFG.arms:
        state = backend.read(arm_cfg.name)
        assert np.abs(state.q - arm_cfg.q0).max() < 2e-3
        assert abs(state.gripper_width - arm_cfg.gripper_width0) < 2e-3
        assert state.q.shape == state.dq.shape == (7,)


def test_invalid_commands_raise(backend):
    q = backend.read("left").q
    with pytest.raises(ValueError, match="finite q and dq of shape"):
        backend.command("left", JointCommand(q[:6], np.zeros(6)))
    with pytest.raises(ValueError, match="finite q and dq of shape"):
        backend.command("left", JointCommand(np.full(7, np.nan), np.zeros(7)))
    with pytest.raises(KeyError, match="unknown arm 'middle'"):
        backend.command("middle", JointCommand(q, np.zeros(7)))
    with pytest.raises(ValueError, match="width"):
        backend.gripper("left", GripperCommand(0.2, 20.0))
    with pytest.raises(ValueError, match="max_force"):
        backend.gripper("left", GripperCommand(0.04, 0.0))


def test_a_ruckig_trajectory_is_tracked_and_the_other_arm_does_not_move(backend):
    q_right = backend.read("right").q.copy()
    goal = backend.read("left").q + np.r_[0.3, -0.2, 0.0, 0.2, 0.0, 0.0, 0.3]
    gaps, _ = follow(backend, "left", goal)
    # At 1 rad/s, 0.03 rad is 30 ms of lag. On two loaded cores franky-sim runs at about half the wall clock and
    # its process, or a bridge, can stall for tens of ms (gaps up to 0.12 rad were seen at single ticks), so the
    # bound is on the median gap: an arm that does not follow (it holds, or lags by a tenth of a second) fails it.
    median = float(np.median(gaps))
    assert median < 0.03, f"set point and measured position were {median:.3f} rad apart (median over the ticks)"
    assert np.abs(backend.read("left").q - goal).max() < 1e-2, "the arm did not settle at the goal"
    assert np.abs(backend.read("right").q - q_right).max() < 2e-3, "cross-talk: the right arm moved"
    assert not backend.health("left").stale


def test_a_stale_stream_holds_within_the_timeout_plus_a_tick_and_resumes(backend):
    for _ in range(10):  # streaming first (a loaded machine may delay a set point past its timeout)
        t_last = hold(backend, 0.1)  # the robot time the last set points were stamped with
        if not backend.health("left").stale:
            break
    q = {a: backend.read(a).q.copy() for a in backend.arms}
    while not backend.health("left").stale:
        backend.wait_tick()
        assert backend.time() - t_last <= TIMEOUT + 3 * DT, "the arm did not hold within the timeout"
    assert backend.time() - t_last >= TIMEOUT - DT
    for _ in range(int(0.2 / DT)):
        backend.wait_tick()
    assert np.abs(backend.read("left").q - q["left"]).max() < 5e-3
    hold(backend, 0.05, q)
    health = backend.health("left")
    assert not health.stale and health.command_age_s < TIMEOUT / 2  # fresh set points again (a few ticks old at most)


def test_the_gripper_closes_and_opens(backend):
    backend.gripper("left", GripperCommand(0.0, 40.0))
    hold(backend, 1.0)
    assert backend.read("left").gripper_width < 5e-3
    assert backend.read("right").gripper_width > 0.075
    backend.gripper("left", GripperCommand(0.08, 40.0))
    hold(backend, 1.0)
    assert backend.read("left").gripper_width > 0.075


# -- what only a bridge does (FrankaBackend + the twin, + the franky bridges) ---------------------------------
@pytest.fixture(params=["twin", "franky"])
def bridge(request):
    """What runs the bridges: `.spec` is what a runtime connects with."""
    return request.getfixturevalue(request.param)


def publish(robot: FrankaBackend, arm: str, sp: Setpoint) -> None:
    robot._session.put(BridgeKeys(robot.spec.franka.prefix).setpoint(arm), sp.encode())


def test_late_and_out_of_order_set_points_are_dropped(bridge):
    robot = FrankaBackend(bridge.spec)
    robot.start()
    try:
        hold(robot, 0.1)
        before = ask(bridge.spec, "left", "info")["dropped"]
        q = robot.read("left").q
        stamp = robot._reports["left"].time
        publish(robot, "left", Setpoint(robot._session_id, 0, q + 0.05, np.zeros(7), stamp, TIMEOUT))  # old seq
        publish(robot, "left", Setpoint(robot._session_id, 10**6, q + 0.05, np.zeros(7), stamp - 1.0, TIMEOUT))
        hold(robot, 0.05, {"left": q, "right": robot.read("right").q})
        after = ask(bridge.spec, "left", "info")["dropped"]
        assert after.get("out_of_order", 0) > before.get("out_of_order", 0)
        assert after.get("late", 0) > before.get("late", 0)
        assert np.abs(robot.read("left").q - q).max() < 2e-3, "a dropped set point moved the arm"
    finally:
        robot.close()


@pytest.mark.parametrize("fault, change", [
    ("jump", lambda q, dq: (q + np.r_[0.2, 0, 0, 0, 0, 0, 0], dq)),
    ("position_limit", lambda q, dq: (np.r_[q[:3], 0.5, q[4:]], dq)),
    ("velocity_limit", lambda q, dq: (q, dq + np.r_[0, 0, 0, 0, 0, 0, 3.0])),
])
def test_a_guard_faults_the_arm_which_holds_until_recovered(bridge, fault, change):
    robot = FrankaBackend(bridge.spec)
    robot.start()
    try:
        hold(robot, 0.05)
        q = robot.read("left").q.copy()
        robot.command("left", JointCommand(*change(q, np.zeros(7))))
        with pytest.raises(ArmFault, match=f"arm 'left' faulted: {fault}.*runtime robot recover") as raised:
            for _ in range(20):
                robot.wait_tick()
                robot.read("left")
        assert raised.value.faults == (fault,)
        hold(robot, 0.2)  # the faulted arm's commands are dropped; the other arm goes on
        assert np.abs(robot.read("left").q - q).max() < 2e-3
        assert robot._reports["left"].faults == (fault,), "a fault cleared itself"
    finally:
        robot.close()
    assert recover(bridge.spec, "left") == 0
    again = FrankaBackend(bridge.spec)
    again.start()  # starts: no fault left
    again.close()
