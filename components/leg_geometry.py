"""The legs' geometry, shared by every component that needs it (the robot, the CPG's joint mapping, the leg
mapping): paper Tables 1-2 in our frame (x forward, y left, z up; DESIGN.md), the standing pose, the servo's range,
eq. (4) and the paper's joint mapping (eqs. 8-9). The robot's own table (`components/robot/parameters.py`) adds the
masses and shapes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from components.legs import N_LEGS, RIGHT_LEGS

#: Table 2 as printed (paper frame): d_x, d_y in mm and phi_i in deg, legs 1..6.
TABLE2_DX_MM: tuple[float, ...] = (33.5, 67.0, 33.5, -33.5, -67.0, -33.5)
TABLE2_DY_MM: tuple[float, ...] = (58.0, 0.0, -58.0, -58.0, 0.0, 58.0)
TABLE2_PHI_DEG: tuple[float, ...] = (-60.0, 0.0, 60.0, 120.0, 180.0, -120.0)
LINK_LENGTHS_M = (0.045, 0.075, 0.135)      # Table 1: links i1, i2, i3

#: Joint range +-150 deg (AX-12A, Robotis e-manual); effort/velocity in the URDF are the datasheet
#: values at 12 V (1.5 N.m stall, 59 rpm); the servo model of the robot FMU scales them to 7.4 V.
JOINT_LIMIT_RAD = 2.618


def hip_position_m(leg: int) -> tuple[float, float]:
    """Hip of leg 1..6 in our body frame: x = y_T2, y = -x_T2 (m)."""
    return TABLE2_DY_MM[leg - 1] / 1000.0, -TABLE2_DX_MM[leg - 1] / 1000.0


def hip_yaw_outward_rad(leg: int) -> float:
    """Yaw of the hip frame so that its x axis points away from the body centre (our frame)."""
    x, y = hip_position_m(leg)
    return math.atan2(y, x)


#: Standing joint angles per leg (hip, knee, ankle) in rad: the knee 0.3 rad up, the ankle folded
#: 1.8 rad down, so the tibia stands almost vertically under the knee (foot 0.1125 m below the hip).
#: The joint mapping's offsets (`JointMapping`) are these angles.
STANDING_JOINT_ANGLES_RAD: tuple[float, float, float] = (0.0, 0.3, -1.8)


def foot_position_eq4(hip_xy_m: tuple[float, float], phi_rad: float, theta: np.ndarray,
                      lengths_m: tuple[float, float, float] = LINK_LENGTHS_M) -> np.ndarray:
    """Eq. (4): foot position in the body frame, shape (3,)."""
    l1, l2, l3 = lengths_m
    t1, t2, t3 = theta
    reach = l1 + l2 * np.cos(t2) + l3 * np.cos(t2 + t3)
    return np.array([hip_xy_m[0] + np.cos(phi_rad + t1) * reach,
                     hip_xy_m[1] + np.sin(phi_rad + t1) * reach,
                     l2 * np.sin(t2) + l3 * np.sin(t2 + t3)])


@dataclass(frozen=True)
class JointMapping:
    """q_ref = offset + gain * signal, per joint (rad; gains in rad per unit of signal).

    Defaults: the standing pose of the robot component (hip 0, knee 0.3, ankle -1.8 rad); hip gain
    0.4 rad per unit of body amplitude, signed so that a rising signal moves every foot forward
    (right legs +, left legs -, hip yaw about +z); knee +0.2 (lift, eq. 4's pitch sign) and
    ankle -0.2 (fold) rad per unit of limb amplitude.
    """

    offset_rad: tuple[float, ...] = field(default_factory=lambda: tuple(
        v for _ in range(N_LEGS) for v in STANDING_JOINT_ANGLES_RAD))
    gain_rad: tuple[float, ...] = field(default_factory=lambda: tuple(
        v for leg in range(1, N_LEGS + 1) for v in ((0.4 if leg in RIGHT_LEGS else -0.4), 0.2, -0.2)))
