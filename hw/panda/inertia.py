"""Identified inertial parameters of the Franka Emika Panda, replacing the placeholder inertias
(0.1 kg*m^2 on every link) of the URDF in the `pybullet` wheel.

Arm links 1-7: C. Gaz, M. Cognetti, A. Oliva, P. Robuffo Giordano, A. De Luca, "Dynamic Identification of
the Franka Emika Panda Robot With Retrieval of Feasible Parameters Using Penalty-Based Optimization",
IEEE Robotics and Automation Letters 4(4), 2019 (the feasible parameter set of its supplementary
material, as also used by franka_description's `inertial.yaml`). Each entry: mass (kg), centre of mass
in the link frame (m), and the rotational inertia about the centre of mass in axes parallel to the link
frame (kg*m^2: Ixx, Iyy, Izz, Ixy, Ixz, Iyz). The link frames are the Craig-DH frames of the Panda, the
same frames as the URDF's.

`panda_link0` is welded to the world, so its inertia never enters the dynamics; its values are
franka_description's. The hand (0.73 kg) and fingers (0.015 kg each) are Franka's published masses with
the inertias franka_description gives them.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class LinkInertia:
    mass: float
    com: tuple[float, float, float]
    inertia: tuple[float, float, float, float, float, float]  # Ixx, Iyy, Izz, Ixy, Ixz, Iyz about the COM


PANDA_INERTIA: dict[str, LinkInertia] = {
    "panda_link0": LinkInertia(
        0.629769, (-0.041018, -0.00014, 0.049974), (0.00315, 0.00388, 0.004285, 8.2904e-07, 0.00015, 8.2299e-06)
    ),
    "panda_link1": LinkInertia(
        4.970684, (0.003875, 0.002081, -0.04762), (0.70337, 0.70661, 0.009117, -0.000139, 0.006772, 0.019169)
    ),
    "panda_link2": LinkInertia(
        0.646926, (-0.003141, -0.02872, 0.003495), (0.007962, 0.02811, 0.025995, -0.003925, 0.010254, 0.000704)
    ),
    "panda_link3": LinkInertia(
        3.228604, (0.027518, 0.039252, -0.066502), (0.037242, 0.036155, 0.01083, -0.004761, -0.011396, -0.012805)
    ),
    "panda_link4": LinkInertia(
        3.587895, (-0.05317, 0.104419, 0.027454), (0.025853, 0.019552, 0.028323, 0.007796, -0.001332, 0.008641)
    ),
    "panda_link5": LinkInertia(
        1.225946, (-0.011953, 0.041065, -0.038437), (0.035549, 0.029474, 0.008627, -0.002117, -0.004037, 0.000229)
    ),
    "panda_link6": LinkInertia(
        1.666555, (0.060149, -0.014117, -0.010517), (0.001964, 0.004354, 0.005433, 0.000109, -0.001158, 0.000341)
    ),
    "panda_link7": LinkInertia(
        0.735522, (0.010517, -0.004252, 0.061597), (0.012516, 0.010027, 0.004815, -0.000428, -0.001196, -0.000741)
    ),
    "panda_hand": LinkInertia(0.73, (-0.01, 0.0, 0.03), (0.001, 0.0025, 0.0017, 0.0, 0.0, 0.0)),
    "panda_leftfinger": LinkInertia(0.015, (0.0, 0.01, 0.02), (2.375e-06, 2.375e-06, 7.5e-07, 0.0, 0.0, 0.0)),
    "panda_rightfinger": LinkInertia(0.015, (0.0, -0.01, 0.02), (2.375e-06, 2.375e-06, 7.5e-07, 0.0, 0.0, 0.0)),
}

# Massless frames of the URDF (welded markers): they carry no inertia at all.
MASSLESS_LINKS = ("panda_link8", "panda_grasptarget")
