"""The leg mapping's equations: the CPG's 18 shaped signals (hip sweep, knee lift, ankle fold per leg;
`components.cpg.equations.joint_signals`) to the robot's 18 joint references.

- `joint`: the paper's mapping (eqs. 8-9 as the CPG implements them): q_ref = offset + gain * signal per joint.
  The hip yaw alone makes the stroke, so every foot moves on an arc about its hip.
- `cartesian` (ours): each foot's target moves on a straight stroke along the body's x axis through its standing
  point, x = x_0 + half_stroke * s_hip, lifted by z = z_0 + lift * s_knee, y = y_0; the joint references follow
  from the closed-form inverse of eq. (4). The ankle's signal is not used (the inverse sets the ankle). The
  timing is the CPG's: the same signals, the same swing windows, the same gait and phase semantics.

Everything is a CasADi expression (so the FMU's C code is generated from the same equations); `numeric_*` evaluate
them. Angles in rad, lengths in m, the body frame of `components/robot/parameters.py` (x forward, z up, hips at
z = 0 as in eq. 4).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from components.leg_geometry import (
    JOINT_LIMIT_RAD,
    LINK_LENGTHS_M,
    STANDING_JOINT_ANGLES_RAD,
    JointMapping,
    foot_position_eq4,
    hip_position_m,
    hip_yaw_outward_rad,
)
from components.legs import JOINT_NAMES, LEG_NUMBERS, N_JOINTS, N_LEGS


def standing_foot_m(leg: int) -> np.ndarray:
    """Leg `leg`'s foot at the standing pose, eq. (4), shape (3,)."""
    return foot_position_eq4(hip_position_m(leg), hip_yaw_outward_rad(leg), np.array(STANDING_JOINT_ANGLES_RAD))


@dataclass(frozen=True)
class CartesianStroke:
    """The Cartesian mapping's two gains: foot travel along x and lift, per unit of the CPG's signal (m)."""

    half_stroke_m: float
    lift_m: float

    @staticmethod
    def like_joint_mapping(mapping: JointMapping | None = None) -> CartesianStroke:
        """The gains that give the joint mapping's middle legs' travel and lift: a middle leg's foot moves
        forward by R_0 sin(g_hip) for a unit hip signal (its hip axis is across the body), and the foot rises as a
        unit knee and ankle signal turn the knee by g_knee and the ankle by g_ankle (eq. 4 at the standing pose)."""
        mapping = mapping or JointMapping()
        g_hip, g_knee, g_ankle = (abs(mapping.gain_rad[1 * 3 + j]) for j in range(3))     # leg 2 (MR)
        theta = np.array(STANDING_JOINT_ANGLES_RAD)
        standing = foot_position_eq4((0.0, 0.0), 0.0, theta)
        lifted = foot_position_eq4((0.0, 0.0), 0.0, theta + np.array([0.0, g_knee, -g_ankle]))
        return CartesianStroke(half_stroke_m=float(standing[0] * math.sin(g_hip)),
                               lift_m=float(lifted[2] - standing[2]))


def inverse_kinematics(hip_xy_m: tuple[float, float], phi_rad: float, target: ca.SX,
                       lengths_m: tuple[float, float, float] = LINK_LENGTHS_M) -> tuple[ca.SX, ca.SX]:
    """The inverse of eq. (4) for one leg: joint angles (3,) that put the foot at `target` (3,), on the branch of
    the standing pose (ankle folded down, theta_3 < 0), and the reach margin (m): negative where no such angles
    exist (farther than l2 + l3 from the knee, nearer than |l2 - l3|, or inside the coxa, R <= l1)."""
    l1, l2, l3 = lengths_m
    dx, dy, z = target[0] - hip_xy_m[0], target[1] - hip_xy_m[1], target[2]
    reach = ca.sqrt(dx**2 + dy**2)
    theta1 = ca.atan2(ca.sin(ca.atan2(dy, dx) - phi_rad), ca.cos(ca.atan2(dy, dx) - phi_rad))
    rho = reach - l1
    distance = ca.sqrt(rho**2 + z**2)
    margin = ca.fmin(ca.fmin((l2 + l3) - distance, distance - abs(l2 - l3)), rho)
    cos_theta3 = ca.fmin(ca.fmax((distance**2 - l2**2 - l3**2) / (2 * l2 * l3), -1.0), 1.0)
    theta3 = -ca.acos(cos_theta3)
    theta2 = ca.atan2(z, rho) - ca.atan2(l3 * ca.sin(theta3), l2 + l3 * ca.cos(theta3))
    return ca.vertcat(theta1, theta2, theta3), margin


def cartesian_targets(signals: ca.SX, half_stroke_m: ca.SX | float, lift_m: ca.SX | float) -> ca.SX:
    """Foot targets (18,) = (x, y, z) per leg from the CPG's signals (18,)."""
    targets = []
    for leg in LEG_NUMBERS:
        x0, y0, z0 = standing_foot_m(leg)
        s_hip, s_knee = signals[3 * (leg - 1)], signals[3 * (leg - 1) + 1]
        targets += [x0 + half_stroke_m * s_hip, y0, z0 + lift_m * s_knee]
    return ca.vertcat(*targets)


def cartesian_references(signals: ca.SX, half_stroke_m: ca.SX | float,
                         lift_m: ca.SX | float) -> tuple[ca.SX, ca.SX, ca.SX]:
    """The Cartesian mapping: joint references (18,), the foot targets they reach (18,) and each leg's reach
    margin (6,)."""
    targets = cartesian_targets(signals, half_stroke_m, lift_m)
    angles, margins = [], []
    for leg in LEG_NUMBERS:
        theta, margin = inverse_kinematics(hip_position_m(leg), hip_yaw_outward_rad(leg),
                                           targets[3 * (leg - 1):3 * leg])
        angles.append(theta)
        margins.append(margin)
    return ca.vertcat(*angles), targets, ca.vertcat(*margins)


def foot_positions(q: ca.SX, lengths_m: tuple[float, float, float] = LINK_LENGTHS_M) -> ca.SX:
    """Eq. (4) for every leg: the feet (18,) = (x, y, z) per leg where joint angles q (18,) put them."""
    l1, l2, l3 = lengths_m
    feet = []
    for leg in LEG_NUMBERS:
        (hx, hy), phi = hip_position_m(leg), hip_yaw_outward_rad(leg)
        t1, t2, t3 = q[3 * (leg - 1)], q[3 * (leg - 1) + 1], q[3 * (leg - 1) + 2]
        reach = l1 + l2 * ca.cos(t2) + l3 * ca.cos(t2 + t3)
        feet += [hx + ca.cos(phi + t1) * reach, hy + ca.sin(phi + t1) * reach, l2 * ca.sin(t2) + l3 * ca.sin(t2 + t3)]
    return ca.vertcat(*feet)


def reach_margins(targets: ca.SX) -> ca.SX:
    """Each leg's reach margin (6,) for foot targets (18,) (`inverse_kinematics`)."""
    return ca.vertcat(*(inverse_kinematics(hip_position_m(leg), hip_yaw_outward_rad(leg),
                                           targets[3 * (leg - 1):3 * leg])[1] for leg in LEG_NUMBERS))


@functools.cache
def casadi_functions() -> dict[str, ca.Function]:
    """The functions the FMU's C code is generated from (and the Python reference evaluates), each giving the
    joint references (18,), the foot targets (18,) and their reach margins (6,): the Cartesian mapping (targets
    first, then the inverse) and the paper's joint mapping (offset + gain * signal, then eq. 4 for the feet)."""
    signals = ca.SX.sym("signals", N_JOINTS)
    half_stroke, lift = ca.SX.sym("half_stroke"), ca.SX.sym("lift")
    offset, gain = ca.SX.sym("offset", N_JOINTS), ca.SX.sym("gain", N_JOINTS)
    q_joint = offset + gain * signals
    feet = foot_positions(q_joint)
    return {"legs_cartesian": ca.Function("legs_cartesian", [signals, half_stroke, lift],
                                          list(cartesian_references(signals, half_stroke, lift))),
            "legs_joint": ca.Function("legs_joint", [signals, offset, gain], [q_joint, feet, reach_margins(feet)])}


class OutOfReachError(ValueError):
    """A Cartesian foot target no joint angles reach (the leg and the margin named)."""


def numeric_cartesian(signals: np.ndarray, stroke: CartesianStroke | None = None) -> np.ndarray:
    """Joint references (18,) of the Cartesian mapping for signals (18,); OutOfReachError if a target is out of
    reach or needs a joint beyond the servo's range."""
    stroke = stroke or CartesianStroke.like_joint_mapping()
    q, _, margins = casadi_functions()["legs_cartesian"](np.asarray(signals, dtype=float), stroke.half_stroke_m,
                                                          stroke.lift_m)
    q, margins = np.array(q, dtype=float).reshape(N_JOINTS), np.array(margins, dtype=float).reshape(N_LEGS)
    if (margins < 0).any():
        leg = int(np.argmin(margins)) + 1
        raise OutOfReachError(f"leg {leg}: foot target out of reach by {-margins[leg - 1] * 1000:.3f} mm")
    beyond = ~(np.abs(q) <= JOINT_LIMIT_RAD)
    if beyond.any():
        joint = int(np.argmax(beyond))
        raise OutOfReachError(f"{JOINT_NAMES[joint]}: the foot target needs {q[joint]:.3f} rad, beyond the "
                              f"servo's +-{JOINT_LIMIT_RAD} rad")
    return q
