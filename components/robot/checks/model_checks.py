"""Model checks of `hexapod verify robot`: the paper's equations (3)-(6) against Pinocchio and an independent
CasADi Lagrangian, eq. (5)'s identities, and resistive force theory against values worked by hand.

The RFT numbers a check compares with are the generic form's values at chosen angles, worked out by hand
from Li, Zhang and Goldman's coefficients (`HAND_VALUES`; the paper's figure maps were not at hand), e.g.
alpha_z(0, 90 deg) = 0.206 + 0.169 + 0.212 + 0.358 + 0.055 = 1 for a horizontal plate pushed straight down.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import casadi as ca
import numpy as np
import pinocchio as pin

from components.legs import JOINTS_PER_LEG, LEG_NUMBERS
from components.robot import fmu as robot_fmu
from components.robot.kinematics import (
    foot_position_eq4,
    foot_transform_eq3,
    jacobian_eq6_corrected,
    jacobian_eq6_printed,
)
from components.robot.parameters import (
    LINK_LENGTHS_M,
    LINK_SHAPES,
    hip_position_m,
    hip_yaw_outward_rad,
    table2_phi_literal_rad,
)
from components.robot.reference import load_model, mass_matrix
from components.robot.terrain import (
    PRESETS,
    RftElement,
    applied_force,
    rft_alpha,
    rft_contact,
    rft_slip_anchor,
    rft_yield_motion,
)
from components.verification import Check

SAMPLES_PER_LEG = 1000            # issue #3, check 1


EQ4_TOLERANCE_M = 1e-12           # issue #3, check 1


EQ6_TOLERANCE = 1e-10             # issue #3, check 2


LAGRANGE_TOLERANCE = 1e-10        # issue #3, check 5


RX_HALF_PI = pin.SE3(pin.utils.rotate("x", math.pi / 2), np.zeros(3))


def _random_leg_angles(rng: np.random.Generator, n: int) -> np.ndarray:
    return rng.uniform(-2.6, 2.6, size=(n, JOINTS_PER_LEG))


def _leg_configuration(model: pin.Model, leg: int, theta: np.ndarray) -> np.ndarray:
    q = pin.neutral(model)
    start = model.joints[model.getJointId(f"leg{leg}_hip")].idx_q
    q[start:start + 3] = theta
    return q


def check_kinematics() -> Iterator[Check]:
    """Eq. (3), (4) and corrected (6) against Pinocchio; the printed (6) shown to differ."""
    model = load_model()
    data = model.createData()
    rng = np.random.default_rng(3)
    eq4_error = eq3_error = eq6_error = printed_error = 0.0
    for leg in LEG_NUMBERS:
        frame = model.getFrameId(f"leg{leg}_foot")
        hip, phi = hip_position_m(leg), hip_yaw_outward_rad(leg)
        column = model.joints[model.getJointId(f"leg{leg}_hip")].idx_v
        for theta in _random_leg_angles(rng, SAMPLES_PER_LEG):
            q = _leg_configuration(model, leg, theta)
            pin.computeJointJacobians(model, data, q)
            pin.updateFramePlacements(model, data)
            placement = data.oMf[frame]
            eq4_error = max(eq4_error, np.abs(foot_position_eq4(hip, phi, theta) - placement.translation).max())
            eq3_error = max(eq3_error, np.abs(foot_transform_eq3(hip, phi, theta)
                                               - (placement * RX_HALF_PI).homogeneous).max())
            jacobian = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)[:3, column:column + 3]
            eq6_error = max(eq6_error, np.abs(jacobian_eq6_corrected(phi, theta) - jacobian).max())
            printed_error = max(printed_error, np.abs(jacobian_eq6_printed(phi, theta) - jacobian).max())
    n = SAMPLES_PER_LEG * len(LEG_NUMBERS)
    yield Check("eq. (4) foot position vs Pinocchio", f"{eq4_error:.2e} m", f"<= {EQ4_TOLERANCE_M:g} m",
                f"issue #3 check 1, {n} random configurations", eq4_error <= EQ4_TOLERANCE_M,
                {"max_error_m": eq4_error})
    yield Check("eq. (3) foot transform vs Pinocchio (DH axes: foot frame * Rx(pi/2))", f"{eq3_error:.2e}",
                f"<= {EQ4_TOLERANCE_M:g}", "issue #3 check 1; Table 3 alpha_1 = pi/2", eq3_error <= EQ4_TOLERANCE_M,
                {"max_error": eq3_error})
    yield Check("eq. (6) corrected vs Pinocchio frame Jacobian", f"{eq6_error:.2e} m/rad", f"<= {EQ6_TOLERANCE:g}",
                "issue #3 check 2; DESIGN.md (parentheses)", eq6_error <= EQ6_TOLERANCE, {"max_error": eq6_error})
    yield Check("eq. (6) as printed differs from the Jacobian", f"{printed_error:.3f} m/rad", "> 0.01",
                "DESIGN.md: -(l1 + l2 c2 + l3 c23 sin t1) should be -sin(t1)(l1 + l2 c2 + l3 c23)",
                printed_error > 0.01, {"max_error": printed_error})


def _wrapped_deg(angle_rad: float) -> float:
    return math.degrees((angle_rad + math.pi) % (2 * math.pi) - math.pi)


def leg_directions_minus_outward_deg() -> list[float]:
    """Per leg, at all joints 0 in the URDF as Pinocchio reads it: the horizontal direction from the hip
    joint to the foot minus the direction from the body centre to the hip joint (deg)."""
    model = load_model()
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    offsets = []
    for leg in LEG_NUMBERS:
        hip = data.oMi[model.getJointId(f"leg{leg}_hip")].translation
        foot = data.oMf[model.getFrameId(f"leg{leg}_foot")].translation
        leg_direction = math.atan2(foot[1] - hip[1], foot[0] - hip[0])
        offsets.append(_wrapped_deg(leg_direction - math.atan2(hip[1], hip[0])))
    return offsets


def check_phi_convention() -> Iterator[Check]:
    """Table 2's phi_i taken literally vs the outward hip yaw of our URDF: where each points every leg."""
    literal = []
    for leg in LEG_NUMBERS:
        x, y = hip_position_m(leg)
        literal.append(_wrapped_deg(table2_phi_literal_rad(leg) - math.atan2(y, x)))
    outward = leg_directions_minus_outward_deg()
    turned = [leg for leg, a in zip(LEG_NUMBERS, literal, strict=True) if abs(a) > 1.0]
    yield Check("Table 2 phi_i literal: leg direction minus outward (deg)", " ".join(f"{a:+.0f}" for a in literal),
                "legs 1, 3, 4, 6 turned by 120", "DESIGN.md (phi_i is minus the polar angle)",
                turned == [1, 3, 4, 6] and all(abs(abs(a) - 120) < 0.02 for a in literal if abs(a) > 1),
                {"offset_deg": literal})
    yield Check("URDF (Pinocchio FK, joints at 0): hip-to-foot direction minus centre-to-hip (deg)",
                " ".join(f"{a:+.0f}" for a in outward), "all 0 (legs point outward)", "DESIGN.md (outward hip yaw)",
                max(abs(a) for a in outward) < 1e-9, {"offset_deg": outward})


def _random_state(model: pin.Model, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    q = pin.randomConfiguration(model, -2.6 * np.ones(model.nq), 2.6 * np.ones(model.nq))
    q[:3] = rng.uniform(-1, 1, 3)
    return q, rng.normal(size=model.nv), rng.normal(size=model.nv)


def check_dynamics_identities(samples: int = 100) -> Iterator[Check]:
    """Floating-base eq. (5): M SPD (CRBA vs RNEA columns), RNEA(ABA) = tau, Mdot - 2C skew."""
    model = load_model()
    data = model.createData()
    rng = np.random.default_rng(5)
    min_eig, crba_rnea, inverse, skew = np.inf, 0.0, 0.0, 0.0
    for _ in range(samples):
        q, v, tau = _random_state(model, rng)
        mass = mass_matrix(model, data, q)
        bias = pin.rnea(model, data, q, np.zeros(model.nv), np.zeros(model.nv))
        columns = np.column_stack([pin.rnea(model, data, q, np.zeros(model.nv), e) - bias for e in np.eye(model.nv)])
        crba_rnea = max(crba_rnea, np.abs(columns - mass).max() / np.abs(mass).max())
        min_eig = min(min_eig, np.linalg.eigvalsh(mass).min())
        acceleration = pin.aba(model, data, q, v, tau)
        inverse = max(inverse, np.abs(pin.rnea(model, data, q, v, acceleration) - tau).max() / np.abs(tau).max())
        eps = 1e-6
        mass_dot = (mass_matrix(model, data, pin.integrate(model, q, eps * v))
                    - mass_matrix(model, data, pin.integrate(model, q, -eps * v))) / (2 * eps)
        n = mass_dot - 2 * pin.computeCoriolisMatrix(model, data, q, v)
        skew = max(skew, np.abs(n + n.T).max() / np.abs(n).max())
    yield Check("eq. (5): M from CRBA equals RNEA columns", f"{crba_rnea:.1e}", "<= 1e-12 relative",
                "identity (issue #3 check 4)", crba_rnea <= 1e-12, {"max_relative": crba_rnea})
    yield Check("eq. (5): M positive definite (smallest eigenvalue)", f"{min_eig:.3e}", "> 0",
                "identity (issue #3 check 4)", min_eig > 0, {"min_eigenvalue": min_eig})
    yield Check("eq. (5): rnea(q, v, aba(q, v, tau)) = tau", f"{inverse:.1e}", "<= 1e-10 relative",
                "identity (issue #3 check 4)", inverse <= 1e-10, {"max_relative": inverse})
    yield Check("eq. (5): Mdot - 2C skew-symmetric (Mdot by central differences)", f"{skew:.1e}",
                "<= 1e-6 relative", "identity (issue #3 check 4); finite differences limit it",
                skew <= 1e-6, {"max_relative": skew})


def power_balance_error(duration_s: float, h: float) -> tuple[float, float]:
    """Without contact and friction dE/dt = tau . v: RK4 on ABA with a smooth torque; (|E - E0 - W|, W) in J."""
    model = load_model()
    data = model.createData()
    rng = np.random.default_rng(7)
    amplitude, frequency = rng.uniform(0.05, 0.2, model.nv), rng.uniform(1, 4, model.nv)
    amplitude[:6] = 0.0                              # the base is unactuated

    def torque(t: float) -> np.ndarray:
        return amplitude * np.sin(2 * np.pi * frequency * t)

    def rhs(q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
        return pin.aba(model, data, q, v, torque(t))

    def energy(q: np.ndarray, v: np.ndarray) -> float:
        return pin.computeKineticEnergy(model, data, q, v) + pin.computePotentialEnergy(model, data, q)

    q, v = pin.neutral(model), np.zeros(model.nv)
    q[2] = 1.0
    e0, work, power_prev, t = energy(q, v), 0.0, 0.0, 0.0
    for _ in range(int(round(duration_s / h))):
        k1v, k1q = rhs(q, v, t), v
        k2v, k2q = rhs(pin.integrate(model, q, 0.5 * h * k1q), v + 0.5 * h * k1v, t + h / 2), v + 0.5 * h * k1v
        k3v, k3q = rhs(pin.integrate(model, q, 0.5 * h * k2q), v + 0.5 * h * k2v, t + h / 2), v + 0.5 * h * k2v
        k4v, k4q = rhs(pin.integrate(model, q, h * k3q), v + h * k3v, t + h), v + h * k3v
        power_mid = torque(t + h / 2) @ (v + 0.5 * h * k2v)
        q = pin.integrate(model, q, h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q))
        v = v + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        t += h
        power_end = torque(t) @ v
        work += h / 6 * (power_prev + 4 * power_mid + power_end)     # Simpson on the step
        power_prev = power_end
    return abs(energy(q, v) - e0 - work), work


def check_power_balance(duration_s: float = 1.0, h: float = 2e-4) -> Iterator[Check]:
    """Power balance to integration accuracy: the error at h and h/2 and the order it shows."""
    error, work = power_balance_error(duration_s, h)
    error_half, _ = power_balance_error(duration_s, h / 2)
    order = math.log2(error / error_half) if error_half > 0 else float("inf")
    yield Check("eq. (5): power balance E(t) - E(0) = int tau . v dt (no contact, 1 s)",
                f"{error:.1e} J (h = {h:g} s), {error_half:.1e} J (h/2): order {order:.1f}; work {abs(work):.2f} J",
                "<= 1e-5 of the work, shrinking with h (order >= 1.5)", "identity (issue #3 check 4); RK4 + Simpson",
                error_half <= 1e-5 * abs(work) and order >= 1.5, {"error_j": error, "error_half_j": error_half,
                                                                  "work_j": work, "order": order})


def lagrangian_leg(leg: int, gravity_m_per_s2: float = 9.81) -> tuple[ca.Function, ca.Function]:
    """M(theta) (3x3) and G(theta) (3,) of one leg on a fixed body, from eq. (4)'s geometry and the
    link boxes of parameters.py: T = sum 1/2 m |v_c|^2 + 1/2 w^T R I R^T w, V = sum m g z_c."""
    theta, theta_dot = ca.SX.sym("theta", 3), ca.SX.sym("theta_dot", 3)
    l1, l2, l3 = LINK_LENGTHS_M
    hx, hy = hip_position_m(leg)
    psi = hip_yaw_outward_rad(leg) + theta[0]
    t2, t23 = theta[1], theta[1] + theta[2]
    horizontal = ca.vertcat(ca.cos(psi), ca.sin(psi), 0)
    hip = ca.vertcat(hx, hy, 0)
    centres = [hip + horizontal * (l1 / 2),
               hip + horizontal * (l1 + l2 / 2 * ca.cos(t2)) + ca.vertcat(0, 0, l2 / 2 * ca.sin(t2)),
               hip + horizontal * (l1 + l2 * ca.cos(t2) + l3 / 2 * ca.cos(t23))
               + ca.vertcat(0, 0, l2 * ca.sin(t2) + l3 / 2 * ca.sin(t23))]
    pitch_axis = ca.vertcat(ca.sin(psi), -ca.cos(psi), 0)        # knee and ankle axes: -y of the hip frame
    z_axis = ca.vertcat(0, 0, 1)
    omegas = [theta_dot[0] * z_axis, theta_dot[0] * z_axis + theta_dot[1] * pitch_axis,
              theta_dot[0] * z_axis + (theta_dot[1] + theta_dot[2]) * pitch_axis]

    def rotation(pitch: ca.SX) -> ca.SX:          # Rz(psi) Ry(-pitch): the link's box axes in the body frame
        rz = ca.vertcat(ca.horzcat(ca.cos(psi), -ca.sin(psi), 0), ca.horzcat(ca.sin(psi), ca.cos(psi), 0),
                        ca.horzcat(0, 0, 1))
        ry = ca.vertcat(ca.horzcat(ca.cos(pitch), 0, -ca.sin(pitch)), ca.horzcat(0, 1, 0),
                        ca.horzcat(ca.sin(pitch), 0, ca.cos(pitch)))
        return rz @ ry

    rotations = [rotation(ca.SX(0)), rotation(t2), rotation(t23)]
    kinetic, potential = 0, 0
    for shape, centre, omega, r in zip(LINK_SHAPES, centres, omegas, rotations, strict=True):
        velocity = ca.jtimes(centre, theta, theta_dot)
        inertia = r @ ca.diag(ca.DM(shape.inertia_kg_m2())) @ r.T
        kinetic += 0.5 * shape.mass_kg * ca.dot(velocity, velocity) + 0.5 * ca.dot(omega, inertia @ omega)
        potential += shape.mass_kg * gravity_m_per_s2 * centre[2]
    mass_matrix = ca.hessian(kinetic, theta_dot)[0]
    return (ca.Function("M", [theta], [ca.substitute(mass_matrix, theta_dot, ca.DM.zeros(3))]),
            ca.Function("G", [theta], [ca.gradient(potential, theta)]))


def check_lagrangian_leg(samples: int = 100) -> Iterator[Check]:
    """One leg with the body fixed: M and G from CasADi's Lagrangian vs Pinocchio (CRBA, RNEA)."""
    model = pin.buildModelFromUrdf(str(robot_fmu.URDF_PATH))
    data = model.createData()
    rng = np.random.default_rng(11)
    m_error = g_error = 0.0
    for leg in LEG_NUMBERS:
        mass_fn, gravity_fn = lagrangian_leg(leg)
        start = model.joints[model.getJointId(f"leg{leg}_hip")].idx_v
        block = slice(start, start + 3)
        for theta in _random_leg_angles(rng, samples):
            q = _leg_configuration(model, leg, theta)
            mass = mass_matrix(model, data, q)
            gravity = pin.computeGeneralizedGravity(model, data, q)
            m_error = max(m_error, np.abs(np.array(mass_fn(theta)) - mass[block, block]).max())
            g_error = max(g_error, np.abs(np.array(gravity_fn(theta)).ravel() - gravity[block]).max())
    yield Check("one leg M(theta): Lagrangian (CasADi, eq. 4 + link boxes) vs CRBA", f"{m_error:.1e} kg.m2",
                f"<= {LAGRANGE_TOLERANCE:g}", "issue #3 check 5", m_error <= LAGRANGE_TOLERANCE, {"max_error": m_error})
    yield Check("one leg G(theta): Lagrangian vs Pinocchio", f"{g_error:.1e} N.m", f"<= {LAGRANGE_TOLERANCE:g}",
                "issue #3 check 5", g_error <= LAGRANGE_TOLERANCE, {"max_error": g_error})


#: (beta, gamma) in deg -> (alpha_z, alpha_x) per unit zeta, by hand from the generic coefficients:
#: alpha_z = A00 + A10 cos 2b + B11 sin(2b + g) + B01 sin g + B-11 sin(-2b + g),
#: alpha_x = C11 cos(2b + g) + C01 cos g + C-11 cos(-2b + g) + D10 sin 2b.
HAND_VALUES: dict[tuple[float, float], tuple[float, float]] = {
    (0.0, 90.0): (0.206 + 0.169 + 0.212 + 0.358 + 0.055, 0.0),                     # pushed straight down
    (0.0, -90.0): (0.206 + 0.169 - 0.212 - 0.358 - 0.055, 0.0),                    # pulled straight up
    (90.0, 0.0): (0.206 - 0.169, 0.124 + 0.253 - 0.007),                           # a vertical plate dragged
    (0.0, 0.0): (0.206 + 0.169, -0.124 + 0.253 + 0.007),                           # a horizontal plate dragged
    (45.0, 90.0): (0.206 + 0.358, 0.124 + 0.007 + 0.088),                          # a tilted plate pushed down
    # general angles, where every term counts (B11 and B-11, C11 and C-11 no longer coincide); evaluated from
    # the formula above as printed in the terrain issue, independently of terrain.py
    (30.0, 60.0): (0.7841344801571299, 0.2717102355330306),
    (-30.0, 60.0): (0.6481684917629731, -0.07721023553303057),
    (60.0, -45.0): (0.058897000027859844, 0.21625320879649107),
    (-75.0, 20.0): (0.02923414590147707, 0.26655424238888026),
    # beyond the fit (|gamma| > 90 deg): Li et al.'s mirror, alpha(b, g) = (alpha_z, -alpha_x)(-b, 180 - g)
    (60.0, 120.0): (0.24793970895252807, 0.01871023553303059),
}


RFT_TOLERANCE = 1e-12


def _plate(beta_deg: float) -> np.ndarray:
    """Unit normal of a plate at attack angle beta in the x-z plane (beta = 0: horizontal, normal up)."""
    b = math.radians(beta_deg)
    return np.array([-math.sin(b), 0.0, math.cos(b)])


def drive_plate(beta_deg: float, gamma_deg: float, depth_m: float, speed_m_per_s: float = 0.01,
                area_m2: float = 1e-4, steps: int = 3000, h: float = 1e-3, direction: float = 1.0,
                ) -> tuple[np.ndarray, float]:
    """Force on a plate moved at constant velocity (direction gamma, positive down; along +x, or -x with
    direction -1) from `depth_m` through the RFT law's passes (predictor, yield, slip, anchor), after `steps`
    steps (it has slipped into steady RFT); and the depth of that last evaluation."""
    sand = PRESETS["soft_sand"]
    up = np.array([0.0, 0.0, 1.0])
    g = math.radians(gamma_deg)
    velocity = speed_m_per_s * np.array([direction * math.cos(g), 0.0, -math.sin(g)])
    position, anchor, engaged = np.array([0.0, 0.0, -depth_m]), np.zeros(3), False
    result, depth = None, depth_m
    for _ in range(steps):
        depth = -float(position[2])
        normal = _plate(beta_deg) * np.array([direction, 1.0, 1.0])       # mirrored with the motion
        element = RftElement(position, velocity, normal, area_m2)
        result = rft_contact(element, anchor, engaged, up, depth, sand)
        motion = rft_yield_motion(element, result, applied_force(result, velocity, velocity, h), up, depth,
                                  sand.rft_zeta_n_per_m3)
        if motion is not None:
            result = rft_contact(element, anchor, engaged, up, depth, sand, motion)
            anchor = rft_slip_anchor(element, result, up, depth, velocity, h, sand)
        else:
            anchor = result.anchor_m
        engaged = result.engaged
        position = position + velocity * h
    return result.force_n, depth


def check_rft_plates() -> Iterator[Check]:
    """The generic form against the hand values; a plate driven through the sand meets alpha |z| A exactly."""
    worst_form = max(max(abs(a - b) for a, b in zip(rft_alpha(math.radians(beta), math.radians(gamma)), expected,
                                                       strict=True))
                     for (beta, gamma), expected in HAND_VALUES.items())
    yield Check(f"RFT generic form at {len(HAND_VALUES)} (beta, gamma) vs values by hand from Li et al.'s coefficients",
                f"{worst_form:.1e}", f"<= {RFT_TOLERANCE:g}", "Li, Zhang, Goldman (2013), Table S2",
                worst_form <= RFT_TOLERANCE, {"max_error": worst_form})
    zeta, depth, area = PRESETS["soft_sand"].rft_zeta_n_per_m3, 0.02, 1e-4
    errors = {}
    for beta, gamma in ((0.0, 90.0), (90.0, 0.0), (45.0, 90.0), (0.0, 0.0), (30.0, 60.0), (60.0, 120.0)):
        force, at_depth = drive_plate(beta, gamma, depth)
        alpha_z, alpha_x = HAND_VALUES[(beta, gamma)]
        expected = np.array([-alpha_x, 0.0, alpha_z]) * zeta * at_depth * area
        errors[f"{beta:g},{gamma:g}"] = float(np.abs(force - expected).max() / np.abs(expected).max())
    worst = max(errors.values())
    yield Check("RFT plate driven 3 cm at 1 cm/s from 2 cm deep (past its elastic travel) vs alpha(beta, gamma) |z| A",
                ", ".join(f"({k} deg) {v:.1e}" for k, v in errors.items()), "<= 1e-9 relative",
                "Li, Zhang, Goldman (2013); terrain.rft_contact", worst <= 1e-9, {"relative": errors})
    forces = {d: drive_plate(90.0, 0.0, d)[0] for d in (0.01, 0.02, 0.04)}
    linear = max(float(np.abs(forces[d] / d - forces[0.02] / 0.02).max() / np.abs(forces[0.02] / 0.02).max())
                 for d in forces)
    yield Check("RFT horizontal drag of a vertical plate at 1, 2 and 4 cm: force proportional to depth",
                f"drag {-forces[0.02][0]:.4f} N at 2 cm; departure from |z| scaling {linear:.1e}",
                "<= 1e-9 relative", "RFT's stress alpha |z| (Li et al. 2013)", linear <= 1e-9,
                {"drag_n": {str(d): float(-f[0]) for d, f in forces.items()}})
    mirrored = {}
    for beta, gamma in ((30.0, 60.0), (45.0, 90.0), (60.0, 120.0), (90.0, 0.0)):
        ahead, _ = drive_plate(beta, gamma, depth)
        back, _ = drive_plate(beta, gamma, depth, direction=-1.0)
        mirrored[f"{beta:g},{gamma:g}"] = float(np.abs(back * np.array([-1.0, 1.0, 1.0]) - ahead).max()
                                               / np.abs(ahead).max())
    worst_mirror = max(mirrored.values())
    yield Check("RFT mirror symmetry: a mirrored plate moving along -x meets the mirrored force",
                ", ".join(f"({k} deg) {v:.1e}" for k, v in mirrored.items()), "<= 1e-9 relative",
                "the medium has no preferred horizontal direction", worst_mirror <= 1e-9, {"relative": mirrored})

