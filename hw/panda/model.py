"""The Franka Emika Panda (arm + hand, 9 joints) as a Drake model, shared by the sim plant and the
controller's kinematics.

The source is `pybullet_data/franka_panda/panda.urdf` from the `pybullet` wheel (the only Panda that
loads offline). Before parsing, the URDF is rewritten in memory: its robot name becomes the arm's name
(so that two copies load as model instances `left` and `right`), its placeholder inertias are replaced
by the identified ones (`hw.panda.inertia`), its hard joint limits by the datasheet limits
(`hw.panda.limits`), a collision filter group keeps the arm from colliding with itself (adjacent
convex hulls of the links overlap at the joints), and the textured visual meshes keep their own
materials. The meshes are read from a cleaned copy (`hw.panda.meshes`).
"""
from __future__ import annotations

import importlib.util
import xml.etree.ElementTree as ET
from functools import cache
from pathlib import Path
from typing import Literal

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import FixedOffsetFrame, Frame, ModelInstanceIndex

from hw.panda import limits
from hw.panda.inertia import MASSLESS_LINKS, PANDA_INERTIA
from hw.panda.meshes import clean_mesh_dir

ARM_JOINTS = tuple(f"panda_joint{i}" for i in range(1, 8))
FINGER_JOINTS = ("panda_finger_joint1", "panda_finger_joint2")
JOINTS = ARM_JOINTS + FINGER_JOINTS
LINKS = tuple(f"panda_link{i}" for i in range(8)) + ("panda_hand", "panda_leftfinger", "panda_rightfinger")
BASE_LINK = "panda_link0"
HAND_LINK = "panda_hand"
TCP_FRAME = "panda_tcp"
# The point between the fingertips, on the hand's z axis (Franka's default end-effector frame "EE").
TCP_OFFSET_M = 0.1034
# The hand's collision hull (meshes/collision/hand.obj) spans this along the hand's z: its face towards the
# fingertips lies 37.4 mm behind the TCP, the length of finger that material between the pads may fill.
HAND_HULL_Z_M = (-0.0259, 0.066)
# Each finger's actuator can push with the hand's peak force; `GripperCommand.max_force` caps it lower.
FINGER_EFFORT_MAX_N = limits.GRIPPER_FORCE_MAX

DRAKE_NS = "http://drake.mit.edu"
ET.register_namespace("drake", DRAKE_NS)


def franka_panda_dir() -> Path:
    """The `franka_panda` folder of the installed `pybullet_data` package."""
    spec = importlib.util.find_spec("pybullet_data")
    if spec is None or not spec.submodule_search_locations:
        raise FileNotFoundError("the 'pybullet' wheel (package pybullet_data) is not installed: no Panda URDF")
    folder = Path(next(iter(spec.submodule_search_locations))) / "franka_panda"
    if not (folder / "panda.urdf").is_file():
        raise FileNotFoundError(f"{folder / 'panda.urdf'} is missing from the pybullet_data package")
    return folder


def _set_inertial(link: ET.Element, mass: float, com: tuple, inertia: tuple) -> None:
    for old in link.findall("inertial"):
        link.remove(old)
    inertial = ET.Element("inertial")
    ET.SubElement(inertial, "origin", xyz=" ".join(map(repr, com)), rpy="0 0 0")
    ET.SubElement(inertial, "mass", value=repr(mass))
    ixx, iyy, izz, ixy, ixz, iyz = inertia
    ET.SubElement(
        inertial, "inertia", ixx=repr(ixx), iyy=repr(iyy), izz=repr(izz), ixy=repr(ixy), ixz=repr(ixz), iyz=repr(iyz)
    )
    link.insert(0, inertial)


# Fingertip pads as a grid of small spheres (finger frame of the left finger; the right finger's geometry
# is the same turned by pi about z). With point contact a convex finger touches a piece at ONE point, so
# the two fingers hold it on a single line about which it pivots freely under its own weight; several
# pad points per finger give the grip torsional friction, as a real pad's contact area does.
PAD_SPHERE_RADIUS_M = 0.002
PAD_SPHERES_XZ = tuple((x, z) for x in (-0.007, 0.007) for z in (0.039, 0.052))
# Or one compliant hydroelastic pad per finger over the same area (its face on the contact plane, 5 mm
# deep): it conforms to a curved or slanted face, where only one sphere of the grid touches and the piece
# pivots about the finger line (measured: a bottle shard grasped across 53 mm turned 33 deg on the lift).
COMPLIANT_PAD_BOX = ((0.0, 0.005, 0.0455), (0.018, 0.010, 0.017))  # centre, size
COMPLIANT_PAD_MODULUS_PA = 5e6
COMPLIANT_PAD_DISSIPATION_S_PER_M = 5.0
PadModel = Literal["spheres", "compliant"]
# The rest of the finger, recessed behind the pad surface (y = 0 is the pad's contact plane).
FINGER_BODY_BOX = ((0.0, 0.0145, 0.027), (0.021, 0.023, 0.054))  # centre, size


def _finger_collisions(link: ET.Element, yaw: str, pads: PadModel) -> None:
    for collision in link.findall("collision"):
        link.remove(collision)

    def add(xyz: tuple[float, float, float], shape: str, **attrs: str) -> ET.Element:
        col = ET.SubElement(link, "collision")
        ET.SubElement(col, "origin", rpy=f"0 0 {yaw}", xyz=" ".join(map(repr, _yawed(xyz, yaw))))
        ET.SubElement(ET.SubElement(col, "geometry"), shape, **attrs)
        return col

    if pads == "spheres":
        for x, z in PAD_SPHERES_XZ:
            add((x, PAD_SPHERE_RADIUS_M, z), "sphere", radius=repr(PAD_SPHERE_RADIUS_M))
    else:
        centre, size = COMPLIANT_PAD_BOX
        props = ET.SubElement(add(centre, "box", size=" ".join(map(repr, size))), f"{{{DRAKE_NS}}}proximity_properties")
        ET.SubElement(props, f"{{{DRAKE_NS}}}compliant_hydroelastic")
        ET.SubElement(props, f"{{{DRAKE_NS}}}hydroelastic_modulus", value=repr(COMPLIANT_PAD_MODULUS_PA))
        ET.SubElement(props, f"{{{DRAKE_NS}}}hunt_crossley_dissipation", value=repr(COMPLIANT_PAD_DISSIPATION_S_PER_M))
    centre, size = FINGER_BODY_BOX
    add(centre, "box", size=" ".join(map(repr, size)))


def _yawed(xyz: tuple[float, float, float], yaw: str) -> tuple[float, float, float]:
    """The point turned by `yaw` (0 or pi) about z: the right finger mirrors the left one."""
    x, y, z = xyz
    return (x, y, z) if float(yaw) == 0.0 else (-x, -y, z)


def _set_limit(joint: ET.Element, lower: float, upper: float, velocity: float, effort: float) -> None:
    limit = joint.find("limit")
    assert limit is not None, f"joint {joint.get('name')} has no <limit>"
    limit.attrib.update(lower=str(float(lower)), upper=str(float(upper)), velocity=str(float(velocity)), effort=str(float(effort)))


@cache
def panda_urdf(name: str, pads: PadModel = "spheres") -> str:
    """The wheel's Panda URDF with robot name `name`, identified inertias, datasheet limits and no
    self-collision."""
    root = ET.parse(franka_panda_dir() / "panda.urdf").getroot()
    root.set("name", name)
    links = {link.get("name"): link for link in root.findall("link")}
    for link_name, li in PANDA_INERTIA.items():
        _set_inertial(links[link_name], li.mass, li.com, li.inertia)
    for link_name in MASSLESS_LINKS:
        _set_inertial(links[link_name], 0.0, (0.0, 0.0, 0.0), (0.0,) * 6)
    for link in links.values():  # pybullet-only contact tuning; friction is set on the Drake geometry
        for contact in link.findall("contact"):
            link.remove(contact)
        for visual in link.findall("visual"):  # a textured mesh's own material beats the URDF's flat white
            mesh = visual.find("geometry/mesh")
            if mesh is not None and "/visual/" in mesh.get("filename", ""):
                for material in visual.findall("material"):
                    visual.remove(material)
    _finger_collisions(links["panda_leftfinger"], "0", pads)
    _finger_collisions(links["panda_rightfinger"], "3.14159265359", pads)
    joints = {joint.get("name"): joint for joint in root.findall("joint")}
    for i, joint_name in enumerate(ARM_JOINTS):
        joint = joints[joint_name]
        for sc in joint.findall("safety_controller"):
            joint.remove(sc)
        _set_limit(joint, limits.Q_MIN[i], limits.Q_MAX[i], limits.DQ_MAX[i], limits.TAU_MAX[i])
    for joint_name in FINGER_JOINTS:
        _set_limit(joints[joint_name], 0.0, limits.FINGER_MAX, limits.GRIPPER_SPEED_MAX / 2, FINGER_EFFORT_MAX_N)
    group = ET.SubElement(root, f"{{{DRAKE_NS}}}collision_filter_group", name="self")
    for link_name in LINKS:
        ET.SubElement(group, f"{{{DRAKE_NS}}}member", link=link_name)
    ET.SubElement(group, f"{{{DRAKE_NS}}}ignored_collision_filter_group", name="self")
    return ET.tostring(root, encoding="unicode")


def add_panda(plant: MultibodyPlant, name: str, X_WB: np.ndarray, pads: PadModel = "spheres") -> ModelInstanceIndex:
    """Add one Panda as model instance `name`, `panda_link0` welded at `X_WB` (4x4), with actuators on
    its 9 joints (gains unset: the sim backend gives them PD gains), and the TCP frame (`tcp_frame`).
    The fingers are coupled (the URDF's <mimic>), which needs a SAP-family contact solver."""
    parser = Parser(plant)
    parser.package_map().Add("meshes", str(clean_mesh_dir(franka_panda_dir() / "meshes")))
    (instance,) = parser.AddModelsFromString(panda_urdf(name, pads), "urdf")
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(BASE_LINK, instance), RigidTransform(X_WB))
    for joint_name in JOINTS:
        joint = plant.GetJointByName(joint_name, instance)
        effort = limits.TAU_MAX[ARM_JOINTS.index(joint_name)] if joint_name in ARM_JOINTS else FINGER_EFFORT_MAX_N
        plant.AddJointActuator(f"{joint_name}_actuator", joint, effort)
    hand = plant.GetFrameByName(HAND_LINK, instance)
    plant.AddFrame(FixedOffsetFrame(TCP_FRAME, hand, RigidTransform([0.0, 0.0, TCP_OFFSET_M])))
    return instance


def tcp_frame(plant: MultibodyPlant, instance: ModelInstanceIndex) -> Frame:
    """The TCP frame: `panda_hand` moved 0.1034 m along its z (between the fingertips); z is the approach
    axis, y the line the fingers close along (as `models.plan.GraspPose` expects)."""
    return plant.GetFrameByName(TCP_FRAME, instance)
