"""The two-layer Hopf CPG, written once as CasADi expressions.

The FMU's C code is generated from the functions built here (`casadi_functions`), and the
stability analysis (`analysis.py`) differentiates the same expressions. Equations (README.md):

  one oscillator (corrected eq. 7):
      xdot = alpha (mu^2 - r^2) x - omega y
      ydot = beta  (mu^2 - r^2) y + omega x            r^2 = x^2 + y^2
  coupling (Campos et al. 2010, replaces the garbled eq. 8):
      zdot_o += k * sum_s R(theta_o - theta_s) z_s / |z_s|
  with theta the oscillator's phase in the pattern, so R rotates each source onto the target's phase.

Oscillator o = 3 (leg - 1) + joint (joint 0 hip, 1 knee, 2 ankle), state z[2o] = x_o, z[2o+1] = y_o.
Body layer: hips coupled by the gait's adjacency. Limb layer: hip -> knee one way at phi_hk,
knee <-> ankle both ways at phi_ka (180 deg). The 37th state of the FMU's integrator is the duty
factor used by the output shaping; it follows the gait's duty factor with a first-order lag.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from components.cpg.gaits import GAIT_BY_NAME
from components.leg_geometry import JointMapping as JointMapping
from components.legs import N_JOINTS, N_LEGS, RIGHT_LEGS

N_OSCILLATORS = N_JOINTS
N_NETWORK_STATES = 2 * N_OSCILLATORS
N_STEP_STATES = N_NETWORK_STATES + 1
#: Keeps z / |z| finite at the origin; far below any amplitude in use.
NORM_EPSILON = 1e-9
#: Layout of the coefficient vector p consumed by `rhs` and `rk4_step`.
COEFFICIENT_LAYOUT: tuple[tuple[str, int], ...] = (
    ("alpha", 1), ("beta", 1), ("omega", 1), ("k", 1), ("mu_body", 1), ("mu", 1),
    ("duty_target", 1), ("gait_time_constant", 1), ("k_body", 1), ("steer", 1),
    ("body_cos", 36), ("body_sin", 36), ("hk_cos", 1), ("hk_sin", 1), ("ka_cos", 1), ("ka_sin", 1),
)
N_COEFFICIENTS = sum(size for _, size in COEFFICIENT_LAYOUT)


def _offsets() -> dict[str, tuple[int, int]]:
    offsets, position = {}, 0
    for name, size in COEFFICIENT_LAYOUT:
        offsets[name] = (position, size)
        position += size
    return offsets


COEFFICIENT_OFFSETS = _offsets()


@dataclass(frozen=True)
class CpgParameters:
    """Physical parameters of the network. Defaults: paper Sec. 3.1-3.2 and DESIGN.md."""

    alpha: float = 100.0           #: convergence rate of x (Sec. 3.1)
    beta: float = 100.0            #: convergence rate of y (Sec. 3.1)
    omega_rad_per_s: float = 3.14  #: oscillator frequency (Sec. 3.2; 0.5 Hz, Sec. 5.1)
    k_coupling: float = 0.1        #: coupling strength (Sec. 3.1)
    mu_body: float = 1.0           #: body-layer (hip) amplitude (Sec. 3.2)
    mu: float = 2.0                #: limb-layer amplitude, DDPG action (Sec. 3.2, eq. 22)
    phi_hk_rad: float = math.pi / 2  #: hip -> knee phase, DDPG action (eq. 22); 90 deg lifts in swing
    phi_ka_rad: float = math.pi    #: knee -> ankle phase (Sec. 3.2: 180 deg)
    gait: str = "tripod"           #: body-layer pattern: tripod, quadruped, wave or mirror_quadruped (gaits.py)
    topology: str = "paper"        #: hip coupling: "paper" (Table 4's non-zero entries) or "all" pairs
    gait_time_constant_s: float = 0.5  #: lag of the output shaping's duty factor after a gait change
    steer: float = 0.0             #: right hips mu_body (1 + steer), left hips mu_body (1 - steer)


# ----------------------------------------------------------------------------- building blocks


def hopf(x: ca.SX, y: ca.SX, mu: ca.SX, alpha: ca.SX, beta: ca.SX, omega: ca.SX) -> tuple[ca.SX, ca.SX]:
    """Corrected eq. (7): limit cycle of radius mu, angular frequency omega (counter-clockwise)."""
    radial = mu**2 - (x**2 + y**2)
    return alpha * radial * x - omega * y, beta * radial * y + omega * x


def hopf_as_printed(x: ca.SX, y: ca.SX, mu: ca.SX, alpha: ca.SX, beta: ca.SX,
                    omega: ca.SX) -> tuple[ca.SX, ca.SX]:
    """Eq. (7) exactly as printed (ydot = ... - omega x): no rotation, no limit cycle."""
    radial = mu**2 - (x**2 + y**2)
    return alpha * radial * x - omega * y, beta * radial * y - omega * x


def _unit(x: ca.SX, y: ca.SX) -> tuple[ca.SX, ca.SX]:
    norm = ca.sqrt(x**2 + y**2 + NORM_EPSILON**2)
    return x / norm, y / norm


def _rotated(cos_a: ca.SX, sin_a: ca.SX, x: ca.SX, y: ca.SX) -> tuple[ca.SX, ca.SX]:
    return cos_a * x - sin_a * y, sin_a * x + cos_a * y


def _coefficient(p: ca.SX, name: str) -> ca.SX:
    start, size = COEFFICIENT_OFFSETS[name]
    return p[start] if size == 1 else p[start:start + size]


def network_rhs(z: ca.SX, p: ca.SX) -> ca.SX:
    """Time derivative of the 36 network states. z: (36,), p: (N_COEFFICIENTS,)."""
    alpha, beta, omega = _coefficient(p, "alpha"), _coefficient(p, "beta"), _coefficient(p, "omega")
    k, mu_body, mu = _coefficient(p, "k"), _coefficient(p, "mu_body"), _coefficient(p, "mu")
    k_body, steer = _coefficient(p, "k_body"), _coefficient(p, "steer")
    body_cos, body_sin = _coefficient(p, "body_cos"), _coefficient(p, "body_sin")
    xs = [z[2 * o] for o in range(N_OSCILLATORS)]
    ys = [z[2 * o + 1] for o in range(N_OSCILLATORS)]
    units = [_unit(xs[o], ys[o]) for o in range(N_OSCILLATORS)]
    derivative = []
    for leg in range(N_LEGS):
        hip, knee, ankle = 3 * leg, 3 * leg + 1, 3 * leg + 2
        for o, amplitude, gain in ((hip, hip_amplitude(mu_body, steer, leg), k_body), (knee, mu, k), (ankle, mu, k)):
            dx, dy = hopf(xs[o], ys[o], amplitude, alpha, beta, omega)
            cx, cy = _coupling_into(o, leg, units, body_cos, body_sin, p)
            derivative += [dx + gain * cx, dy + gain * cy]
    return ca.vertcat(*derivative)


def hip_amplitude(mu_body: ca.SX, steer: ca.SX, leg: int) -> ca.SX:
    """The hip oscillator's radius of leg index `leg` (0-based): mu_body (1 + steer) on the right side,
    mu_body (1 - steer) on the left (steering: a longer stroke on one side turns the robot)."""
    side = 1.0 if leg + 1 in RIGHT_LEGS else -1.0
    return mu_body * (1 + side * steer)


def _coupling_into(o: int, leg: int, units: list, body_cos: ca.SX, body_sin: ca.SX,
                   p: ca.SX) -> tuple[ca.SX, ca.SX]:
    """Sum of rotated unit vectors of the sources of oscillator o (without the factor k)."""
    joint = o - 3 * leg
    if joint == 0:
        cx, cy = 0, 0
        for source_leg in range(N_LEGS):
            if source_leg == leg:
                continue
            index = 6 * leg + source_leg
            rx, ry = _rotated(body_cos[index], body_sin[index], *units[3 * source_leg])
            cx, cy = cx + rx, cy + ry
        return cx, cy
    hk_cos, hk_sin = _coefficient(p, "hk_cos"), _coefficient(p, "hk_sin")
    ka_cos, ka_sin = _coefficient(p, "ka_cos"), _coefficient(p, "ka_sin")
    if joint == 1:  # knee: from its hip (theta_knee - theta_hip = phi_hk), from its ankle (-phi_ka)
        from_hip = _rotated(hk_cos, hk_sin, *units[3 * leg])
        from_ankle = _rotated(ka_cos, -ka_sin, *units[3 * leg + 2])
        return from_hip[0] + from_ankle[0], from_hip[1] + from_ankle[1]
    return _rotated(ka_cos, ka_sin, *units[3 * leg + 1])  # ankle: from its knee (+phi_ka)


def coefficients(alpha: ca.SX, beta: ca.SX, omega: ca.SX, k: ca.SX, mu_body: ca.SX, mu: ca.SX,
                 phi_hk: ca.SX, phi_ka: ca.SX, hip_phase: ca.SX, adjacency: ca.SX, duty_target: ca.SX,
                 gait_time_constant: ca.SX, k_body: ca.SX, steer: ca.SX) -> ca.SX:
    """The coefficient vector p. hip_phase: (6,) rad; adjacency: (36,) row-major, [target, source]; k_body the
    hips' coupling (k but during a gait transition), steer the left/right hip amplitude difference."""
    body_cos, body_sin = [], []
    for target in range(N_LEGS):
        for source in range(N_LEGS):
            angle = hip_phase[target] - hip_phase[source]
            weight = adjacency[6 * target + source]
            body_cos.append(weight * ca.cos(angle))
            body_sin.append(weight * ca.sin(angle))
    return ca.vertcat(alpha, beta, omega, k, mu_body, mu, duty_target, gait_time_constant, k_body, steer,
                      *body_cos, *body_sin, ca.cos(phi_hk), ca.sin(phi_hk), ca.cos(phi_ka), ca.sin(phi_ka))


def step_rhs(z: ca.SX, p: ca.SX) -> ca.SX:
    """Derivative of the 37 integrator states (network + duty factor of the output shaping)."""
    duty = z[N_NETWORK_STATES]
    duty_rate = (_coefficient(p, "duty_target") - duty) / _coefficient(p, "gait_time_constant")
    return ca.vertcat(network_rhs(z[:N_NETWORK_STATES], p), duty_rate)


def rk4_step(z: ca.SX, p: ca.SX, h: ca.SX) -> ca.SX:
    """One classical Runge-Kutta step of size h for the 37 integrator states."""
    k1 = step_rhs(z, p)
    k2 = step_rhs(z + h / 2 * k1, p)
    k3 = step_rhs(z + h / 2 * k2, p)
    k4 = step_rhs(z + h * k3, p)
    return z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def pattern_state(hip_phase: ca.SX, phi_hk: ca.SX, phi_ka: ca.SX, mu_body: ca.SX, mu: ca.SX,
                  duty: ca.SX, steer: ca.SX) -> ca.SX:
    """The 37 integrator states on the gait's pattern at t = 0 (radii the hips' amplitudes and mu)."""
    state = []
    for leg in range(N_LEGS):
        hip = hip_phase[leg]
        for phase, radius in ((hip, hip_amplitude(mu_body, steer, leg)), (hip + phi_hk, mu),
                              (hip + phi_hk + phi_ka, mu)):
            state += [radius * ca.cos(phase), radius * ca.sin(phase)]
    return ca.vertcat(*state, duty)


# ----------------------------------------------------------------------------- output shaping


def _wrap(angle: ca.SX) -> ca.SX:
    return ca.atan2(ca.sin(angle), ca.cos(angle))


def swing_window(angle: ca.SX, half_width: ca.SX) -> ca.SX:
    """cos-shaped bump: 1 at angle 0, falling to 0 at |angle| = half_width, 0 beyond. angle in (-pi, pi]."""
    return ca.cos(ca.fmin(ca.fabs(angle) * (math.pi / 2) / half_width, math.pi / 2))


def hip_signal(x: ca.SX, y: ca.SX, half_width: ca.SX) -> ca.SX:
    """Hip sweep r sin(u'), u = psi + pi/2 warped so the forward sweep lasts the swing window.

    With duty factor 0.5 (half_width pi/2) this is exactly x. Forward motion (rising signal)
    happens while |u| < half_width, i.e. for (1 - duty) of the cycle.
    """
    r = ca.sqrt(x**2 + y**2)
    u = _wrap(ca.atan2(y, x) + math.pi / 2)
    inside = u * (math.pi / 2) / half_width
    outside = ca.sign(u) * (math.pi / 2 + (ca.fabs(u) - half_width) * (math.pi / 2) / (math.pi - half_width))
    return r * ca.sin(ca.if_else(ca.fabs(u) <= half_width, inside, outside))


def joint_signals(z: ca.SX) -> ca.SX:
    """(18,) shaped signals: hip sweep, knee lift, ankle fold, per leg; z: (37,).

    Knee lift = r_k * window(psi_k): positive only while the knee oscillator is in its swing window
    (|psi_k| < pi (1 - duty)), zero in stance. Ankle fold = r_a * window(psi_a - pi): the ankle runs
    in antiphase to the knee, so it folds in the same window.
    """
    duty = ca.fmin(ca.fmax(z[N_NETWORK_STATES], 0.05), 0.95)
    half_width = math.pi * (1 - duty)
    signals = []
    for leg in range(N_LEGS):
        hx, hy = z[6 * leg], z[6 * leg + 1]
        kx, ky = z[6 * leg + 2], z[6 * leg + 3]
        ax, ay = z[6 * leg + 4], z[6 * leg + 5]
        signals.append(hip_signal(hx, hy, half_width))
        signals.append(ca.sqrt(kx**2 + ky**2) * swing_window(ca.atan2(ky, kx), half_width))
        signals.append(ca.sqrt(ax**2 + ay**2) * swing_window(_wrap(ca.atan2(ay, ax) - math.pi), half_width))
    return ca.vertcat(*signals)


# ----------------------------------------------------------------------------- functions


@functools.cache
def casadi_functions() -> dict[str, ca.Function]:
    """The functions generated into the FMU's C code (and evaluated as the Python reference)."""
    z = ca.SX.sym("z", N_STEP_STATES)
    p = ca.SX.sym("p", N_COEFFICIENTS)
    h = ca.SX.sym("h")
    scalars = {name: ca.SX.sym(name) for name in (
        "alpha", "beta", "omega", "k", "mu_body", "mu", "phi_hk", "phi_ka", "duty_target",
        "gait_time_constant", "k_body", "steer")}
    hip_phase = ca.SX.sym("hip_phase", N_LEGS)
    adjacency = ca.SX.sym("adjacency", N_LEGS * N_LEGS)
    s = scalars
    p_expr = coefficients(s["alpha"], s["beta"], s["omega"], s["k"], s["mu_body"], s["mu"], s["phi_hk"],
                          s["phi_ka"], hip_phase, adjacency, s["duty_target"], s["gait_time_constant"],
                          s["k_body"], s["steer"])
    return {
        "cpg_coefficients": ca.Function(
            "cpg_coefficients",
            [s["alpha"], s["beta"], s["omega"], s["k"], s["mu_body"], s["mu"], s["phi_hk"], s["phi_ka"],
             hip_phase, adjacency, s["duty_target"], s["gait_time_constant"], s["k_body"], s["steer"]], [p_expr]),
        "cpg_step": ca.Function("cpg_step", [z, p, h], [rk4_step(z, p, h)]),
        "cpg_signals": ca.Function("cpg_signals", [z], [joint_signals(z)]),
        "cpg_pattern": ca.Function(
            "cpg_pattern", [hip_phase, s["phi_hk"], s["phi_ka"], s["mu_body"], s["mu"], s["duty_target"],
                            s["steer"]],
            [pattern_state(hip_phase, s["phi_hk"], s["phi_ka"], s["mu_body"], s["mu"], s["duty_target"],
                           s["steer"])]),
        "cpg_network_rhs": ca.Function("cpg_network_rhs", [z[:N_NETWORK_STATES], p],
                                       [network_rhs(z[:N_NETWORK_STATES], p)]),
    }


def numeric_coefficients(params: CpgParameters) -> np.ndarray:
    """p for `params`, shape (N_COEFFICIENTS,)."""
    gait = GAIT_BY_NAME[params.gait]
    f = casadi_functions()["cpg_coefficients"]
    p = f(params.alpha, params.beta, params.omega_rad_per_s, params.k_coupling, params.mu_body, params.mu,
          params.phi_hk_rad, params.phi_ka_rad, gait.hip_phase_rad(),
          gait.adjacency(params.topology).reshape(-1), gait.duty_factor, params.gait_time_constant_s,
          params.k_coupling, params.steer)
    return np.array(p, dtype=float).reshape(-1)


def numeric_pattern(params: CpgParameters) -> np.ndarray:
    """The 37 integrator states on the pattern, shape (37,)."""
    gait = GAIT_BY_NAME[params.gait]
    f = casadi_functions()["cpg_pattern"]
    z = f(gait.hip_phase_rad(), params.phi_hk_rad, params.phi_ka_rad, params.mu_body, params.mu,
          gait.duty_factor, params.steer)
    return np.array(z, dtype=float).reshape(-1)
