"""The `sim` backend: a Drake MultibodyPlant with two Pandas facing each other across a table, free
bodies for the pieces, and RGB-D cameras.

How the real robot is modelled:
- Arm: the Panda's own joint impedance loop, as Drake's implicit PD-controlled actuators (gains from
  `controller.kp/kd`, set point from `command()`) plus gravity compensation fed forward at every
  control tick (the real Panda compensates its own gravity; a held load is not compensated).
- Watchdog: a set point older than `controller.command_timeout_s` is stale; the arm is then held
  where it was when the stream stopped, and `health(arm).stale` says so.
- Gripper: like franka's `grasp()`: the fingers travel towards the commanded width at the configured
  speed, and the finger set point never runs further than `max_force / kp` past the measured finger
  position, so the squeeze on a blocked finger never exceeds `max_force`.
"""
from __future__ import annotations

import threading
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Union

import numpy as np
from pydrake.geometry import SceneGraph
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.tree import BodyIndex, ModelInstanceIndex, PdControllerGains, RigidBody
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, FixedInputPortValue

from hw.backend import Backend
from hw.config import ArmConfig, ArmControlConfig
from hw.panda import limits
from hw.panda.model import ARM_JOINTS, FINGER_JOINTS, add_panda
from hw.sim.bodies import FreeBody, add_free_body
from hw.sim.camera import CameraRig
from hw.sim.config import SceneConfig, SimConfig, TableConfig
from hw.sim.rolling import RollingResistance
from hw.sim.scene import add_table, make_rigid_hydroelastic, set_friction
from hw.sim.truth import SimTruth, body_key
from hw.types import ArmHealth, ArmState, ColourImage, ContactReading, Frame, GripperCommand, JointCommand

Piece = Union[FreeBody, Any]  # Any: an objects.PieceAsset (name, visual/collision OBJs, mass properties)

# Where a robot's piece starts: this far from its base towards the table centre (under its ready TCP).
SIDE_REACH_M = 0.35
# Finger position loop: stiff enough that a 70 N squeeze needs only 7 mm of set-point lead.
FINGER_KP = 1.0e4  # N/m
FINGER_KD = 20.0  # N*s/m


class _ArmChannel:
    """Per-arm command state: the set point the impedance loop tracks and the gripper's."""

    def __init__(self, q0: np.ndarray, width0: float, force: float) -> None:
        self.q_set = q0.copy()
        self.dq_set = np.zeros(limits.ARM_DOF)
        self.last_command_time = -np.inf
        self.holding = True
        self.finger_goal = width0 / 2
        self.finger_target = width0 / 2
        self.max_force = force
        # What the impedance loop tracks, rewritten in place each tick: [q_set, fingers, dq_set, 0, 0].
        self.desired_state = np.zeros(2 * (limits.ARM_DOF + 2))


class SimBackend(Backend):
    def __init__(self, sim: SimConfig, arms: Sequence[ArmConfig], control: ArmControlConfig, scene: SceneConfig,
                 seed: int = 0, pieces: list[Piece] | None = None) -> None:
        """`control`: how the arms' joint loop follows set points (`controller:` in robot.yaml); `seed` with
        `scene.placement_seed` draws where the pieces start. `pieces`: the free bodies of the scene, either
        `objects.PieceAsset`s (placed one on each robot's side) or `FreeBody`s (placed where they say)."""
        self._arms = tuple(arms)
        self._control = control
        self.arms = tuple(arm.name for arm in self._arms)
        self._period = 1.0 / control.rate_hz
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlant(_plant_config(sim), builder)
        placed = _place(list(pieces or []), self._arms, scene, seed)
        self._instances, self._pieces = _populate(plant, scene_graph, self._arms, scene, placed, sim.finger_pads)
        self._set_gains(plant)
        plant.Finalize()
        self._diagram = builder.Build()
        self._plant = plant
        self._simulator = Simulator(self._diagram)
        self._simulator.set_target_realtime_rate(sim.realtime_rate)
        self._root = self._simulator.get_mutable_context()
        self._ctx = plant.GetMyMutableContextFromRoot(self._root)
        self._rolling = RollingResistance(plant, self._pieces.values(), sim.rolling_damping_s, self._period)
        # Cameras look at a twin of the plant that only renders, so that stepping never pays for keeping
        # render engines up to date.
        self._cameras = (
            CameraRig(scene.cameras, lambda p, sg: _populate(p, sg, self._arms, scene, placed, sim.finger_pads), _plant_config(sim))
            if scene.cameras
            else None
        )
        # The segmentation a real camera pipeline would give: one class per object part. Robot links and
        # the table render with labels too, but they are not parts, so they are not named.
        self._label_names = {
            i: key for i in range(plant.num_bodies())
            if (key := body_key(plant, plant.get_body(BodyIndex(i)), self._instances)) in self._pieces
        }
        self._channels: dict[str, _ArmChannel] = {}
        self._desired_ports: dict[str, FixedInputPortValue] = {}
        self._ff_ports: dict[str, FixedInputPortValue] = {}
        self._t0 = 0.0
        self._started = False
        self._closed = False
        self._lock = threading.Lock()  # the plant's context: stepped on the control thread, read by skills
        self._truth: SimTruth | None = None

    def _set_gains(self, plant) -> None:
        ctrl = self._control
        for instance in self._instances.values():
            for i, name in enumerate(ARM_JOINTS):
                actuator = plant.GetJointActuatorByName(f"{name}_actuator", instance)
                actuator.set_controller_gains(PdControllerGains(p=ctrl.kp[i], d=ctrl.kd[i]))
            for name in FINGER_JOINTS:
                actuator = plant.GetJointActuatorByName(f"{name}_actuator", instance)
                actuator.set_controller_gains(PdControllerGains(p=FINGER_KP, d=FINGER_KD))

    # -- lifecycle -------------------------------------------------------------------------------------
    def start(self) -> None:
        if self._closed:
            raise RuntimeError("SimBackend.start(): the backend was closed")
        plant, ctx = self._plant, self._ctx
        force = self._control.gripper.max_force_n
        for arm_cfg in self._arms:
            instance = self._instances[arm_cfg.name]
            q0 = np.asarray(arm_cfg.q0, dtype=float)
            w0 = arm_cfg.gripper_width0
            plant.SetPositions(ctx, instance, np.r_[q0, w0 / 2, w0 / 2])
            plant.SetVelocities(ctx, instance, np.zeros(9))
            self._channels[arm_cfg.name] = _ArmChannel(q0, w0, force)
            self._desired_ports[arm_cfg.name] = plant.get_desired_state_input_port(instance).FixValue(
                ctx, np.zeros(18)
            )
            self._ff_ports[arm_cfg.name] = plant.get_actuation_input_port(instance).FixValue(ctx, np.zeros(9))
        self._update_inputs()
        self._simulator.Initialize()
        self._t0 = self._root.get_time()
        self._started = True
        for camera in self.cameras():  # the renderer's first frame costs ~0.5 s: pay it before the episode
            self.frame(camera)

    def close(self) -> None:
        self._closed = True
        self._started = False

    # -- reads ----------------------------------------------------------------------------------------
    def _instance(self, arm: str):
        if not self._started:
            raise RuntimeError("SimBackend: call start() before reading or commanding the robot")
        try:
            return self._instances[arm]
        except KeyError:
            raise KeyError(f"unknown arm '{arm}' (the robot has {list(self.arms)})") from None

    def read(self, arm: str) -> ArmState:
        instance = self._instance(arm)
        q = self._plant.GetPositions(self._ctx, instance)
        v = self._plant.GetVelocities(self._ctx, instance)
        return ArmState(
            q=q[:7],
            dq=v[:7],
            gripper_width=float(q[7] + q[8]),
            gripper_speed=float(v[7] + v[8]),
            contact=ContactReading(lambda: self._contact(instance)),
        )

    def _contact(self, instance: ModelInstanceIndex) -> tuple[np.ndarray, float]:
        """External joint torques and finger squeeze from the contact forces of the plant's latest step:
        the step of the read that asks, as long as it asks before the next tick (the loop's skills do).
        Under the lock, as a skill's thread may ask while the control thread steps."""
        with self._lock:
            contact = self._plant.get_generalized_contact_forces_output_port(instance).Eval(self._ctx)
        return np.array(contact[:7]), float(max(0.0, (contact[7] + contact[8]) / 2))

    def health(self, arm: str) -> ArmHealth:
        self._instance(arm)
        ch = self._channels[arm]
        return ArmHealth(stale=ch.holding, command_age_s=self.time() - ch.last_command_time)

    def time(self) -> float:
        return self._root.get_time() - self._t0

    # -- commands -------------------------------------------------------------------------------------
    def command(self, arm: str, cmd: JointCommand) -> None:
        self._instance(arm)
        q, dq = np.asarray(cmd.q, dtype=float), np.asarray(cmd.dq, dtype=float)
        if q.shape != (7,) or dq.shape != (7,) or not (np.isfinite(q).all() and np.isfinite(dq).all()):
            raise ValueError(f"arm '{arm}': a joint command needs finite q and dq of shape (7,), got {q!r}, {dq!r}")
        ch = self._channels[arm]
        ch.q_set, ch.dq_set = q, dq
        ch.last_command_time = self.time()
        ch.holding = False

    def gripper(self, arm: str, cmd: GripperCommand) -> None:
        self._instance(arm)
        if not 0.0 < cmd.max_force <= limits.GRIPPER_FORCE_MAX:
            raise ValueError(
                f"arm '{arm}': gripper max_force {cmd.max_force} N must be in (0, {limits.GRIPPER_FORCE_MAX}]"
            )
        if not 0.0 <= cmd.width <= limits.GRIPPER_WIDTH_MAX:
            raise ValueError(f"arm '{arm}': gripper width {cmd.width} m must be in [0, {limits.GRIPPER_WIDTH_MAX}]")
        ch = self._channels[arm]
        ch.finger_goal = cmd.width / 2
        ch.max_force = cmd.max_force

    # -- stepping -------------------------------------------------------------------------------------
    def _update_inputs(self) -> None:
        plant, ctx = self._plant, self._ctx
        now = self.time()
        tau_g = plant.CalcGravityGeneralizedForces(ctx)
        finger_step = self._control.gripper.speed_mps / 2 * self._period
        for arm, instance in self._instances.items():
            ch = self._channels[arm]
            q = plant.GetPositions(ctx, instance)
            if not ch.holding and now - ch.last_command_time > self._control.command_timeout_s:
                ch.holding = True
                ch.q_set, ch.dq_set = q[:7].copy(), np.zeros(7)
            ch.finger_target += _clamp(ch.finger_goal - ch.finger_target, -finger_step, finger_step)
            lead = ch.max_force / FINGER_KP
            desired = ch.desired_state
            desired[:7] = ch.q_set
            desired[7] = _clamp(ch.finger_target, q[7] - lead, q[7] + lead)
            desired[8] = _clamp(ch.finger_target, q[8] - lead, q[8] + lead)
            desired[9:16] = ch.dq_set
            _write(self._desired_ports[arm], desired)
            _write(self._ff_ports[arm], -plant.GetVelocitiesFromArray(instance, tau_g))

    def wait_tick(self) -> None:
        if not self._started:
            raise RuntimeError("SimBackend.wait_tick(): call start() first")
        with self._lock:
            self._update_inputs()
            self._simulator.AdvanceTo(self._root.get_time() + self._period)
            self._rolling.apply(self._ctx)

    # -- cameras and truth ----------------------------------------------------------------------------
    def cameras(self) -> tuple[str, ...]:
        return self._cameras.names if self._cameras else ()

    def frame(self, camera: str) -> Frame:
        if self._cameras is None:
            raise KeyError(f"unknown camera '{camera}': the scene has no cameras")
        return self._cameras.render(camera, self._plant.GetPositions(self._ctx), self.time(), self._label_names)

    def colour_image(self, camera: str, scale: float) -> ColourImage:
        """`camera`'s colour image alone, at `scale` times its resolution (the recording's own images)."""
        if self._cameras is None:
            raise KeyError(f"unknown camera '{camera}': the scene has no cameras")
        return self._cameras.render_colour(camera, self._plant.GetPositions(self._ctx), self.time(), scale)

    def truth(self) -> SimTruth:
        """The plant's ground truth (made once: it reads the live context)."""
        if self._truth is None:
            self._truth = SimTruth(self._plant, self._ctx, self._instances, self._pieces)
        return self._truth


def _plant_config(sim: SimConfig) -> MultibodyPlantConfig:
    """Point contact everywhere, except between compliant pads and the pieces (rigid hydroelastic)."""
    return MultibodyPlantConfig(
        time_step=sim.time_step, discrete_contact_approximation=sim.contact_approximation,
        contact_model="point" if sim.finger_pads == "spheres" else "hydroelastic_with_fallback",
    )


def _populate(
    plant: MultibodyPlant, scene_graph: SceneGraph, arms: Sequence[ArmConfig], scene: SceneConfig,
    placed: list[tuple[Piece, np.ndarray]], pads: str,
) -> tuple[dict[str, ModelInstanceIndex], dict[str, RigidBody]]:
    """Everything the world holds: the two Pandas (with `pads`), the table and the free bodies, with
    friction set."""
    instances = {arm.name: add_panda(plant, arm.name, arm.base.matrix(), pads) for arm in arms}
    add_table(plant, scene.table)
    bodies = {}
    for piece, X_WB in placed:
        if isinstance(piece, FreeBody):
            bodies[piece.name] = add_free_body(plant, piece)
        else:
            from objects.drake import add_piece

            bodies[piece.name] = add_piece(plant, piece, piece.name, friction=scene.friction)
            plant.SetDefaultFloatingBaseBodyPose(bodies[piece.name], RigidTransform(X_WB))
    set_friction(plant, scene_graph, scene.friction)
    if pads == "compliant":
        make_rigid_hydroelastic(plant, scene_graph, list(bodies.values()))
    return instances, bodies


def piece_sides(arms: Sequence[ArmConfig], table: TableConfig) -> tuple[np.ndarray, np.ndarray]:
    """Per arm, the table point in front of it where its piece starts: `SIDE_REACH_M` from the base
    towards the table's centre."""
    centre = np.asarray(table.center_xy, dtype=float)
    sides = []
    for arm in arms:
        base = np.asarray(arm.base.xyz[:2], dtype=float)
        towards = centre - base
        distance = np.linalg.norm(towards)
        sides.append(base + (towards / distance * SIDE_REACH_M if distance > 1e-9 else 0.0))
    return sides[0], sides[1]


def _place(pieces: list[Piece], arms: Sequence[ArmConfig], scene: SceneConfig, seed: int
           ) -> list[tuple[Piece, np.ndarray]]:
    """Start poses: a `FreeBody` brings its own; object pieces are put one on each robot's side by
    `objects.placement.initial_poses`, drawn from the episode seed and `scene.placement_seed`."""
    names = [p.name for p in pieces]
    if len(set(names)) != len(names):
        raise ValueError(f"piece names must be unique (got {names})")
    assets = [p for p in pieces if not isinstance(p, FreeBody)]
    poses: dict[str, np.ndarray] = {}
    if assets:
        from objects.placement import initial_poses

        rng = np.random.default_rng([seed, scene.placement_seed])
        drawn = initial_poses(
            _PieceSet(tuple(assets)), rng, table_top_z=scene.table.top_z, sides=piece_sides(arms, scene.table)
        )
        poses = {p.name: X for p, X in zip(assets, drawn)}
    return [(p, p.X_WB if isinstance(p, FreeBody) else poses[p.name]) for p in pieces]


@dataclass(frozen=True)
class _PieceSet:
    """What `initial_poses` reads of an asset: its pieces."""

    pieces: tuple


def _clamp(value: float, low: float, high: float) -> float:
    """np.clip's result for one float, without its overhead (it runs several times per tick)."""
    return min(max(value, low), high)


def _write(port_value: FixedInputPortValue, vector: np.ndarray) -> None:
    """Overwrite a fixed vector input in place (and tell its dependents it changed)."""
    port_value.GetMutableData().get_mutable_value().SetFromVector(vector)
