"""Limit-cycle analysis of the CPG with CasADi: shooting, monodromy matrix, Floquet multipliers.

A periodic orbit z(t + T) = z(t) is found by Newton's method on (z0, T) with the flow map
Phi_T(z0) from CVODES (forward sensitivities give dPhi/dz0 and dPhi/dT) and a phase condition
z0[phase_index] = fixed value (a Poincare section). At the solution dPhi/dz0 is the monodromy
matrix; its eigenvalues are the Floquet multipliers. One of them is 1 (the time shift along the
orbit); the orbit is asymptotically stable when all the others have modulus < 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from components.cpg.equations import (
    N_NETWORK_STATES,
    CpgParameters,
    casadi_functions,
    hopf,
    hopf_as_printed,
    numeric_coefficients,
    numeric_pattern,
)

#: CVODES tolerances for the shooting; the multiplier checks need ~1e-9 or better.
INTEGRATOR_TOLERANCE = 1e-12


class NoPeriodicOrbit(Exception):  # noqa: N818 - a result, not a failure of the code
    """Newton's method found no periodic orbit from the given guess."""


@dataclass(frozen=True)
class PeriodicOrbit:
    """A converged periodic orbit and its Floquet multipliers."""

    state0: np.ndarray        #: (n,) a point on the orbit
    period_s: float
    monodromy: np.ndarray     #: (n, n)
    multipliers: np.ndarray   #: (n,) complex, by decreasing modulus
    newton_iterations: int
    residual: float

    @property
    def trivial_index(self) -> int:
        return int(np.argmin(np.abs(self.multipliers - 1.0)))

    @property
    def trivial_multiplier(self) -> complex:
        """The multiplier closest to 1 (the phase direction)."""
        return complex(self.multipliers[self.trivial_index])

    @property
    def largest_other_modulus(self) -> float:
        """Largest |multiplier| among the non-trivial ones."""
        others = np.delete(self.multipliers, self.trivial_index)
        return float(np.max(np.abs(others))) if others.size else 0.0

    @property
    def stable(self) -> bool:
        return self.largest_other_modulus < 1.0


def flow_with_sensitivities(rhs: ca.Function, n: int) -> ca.Function:
    """(z0, T) -> (Phi_T(z0), dPhi/dz0, dPhi/dT) by CVODES on normalised time s in [0, 1]."""
    z = ca.SX.sym("z", n)
    period = ca.SX.sym("T")
    flow = ca.integrator("flow", "cvodes", {"x": z, "p": period, "ode": period * rhs(z)}, 0.0, 1.0,
                         {"abstol": INTEGRATOR_TOLERANCE, "reltol": INTEGRATOR_TOLERANCE,
                          "max_num_steps": 2_000_000})
    return flow.factory("flow_sens", ["x0", "p"], ["xf", "jac:xf:x0", "jac:xf:p"])


def find_periodic_orbit(rhs: ca.Function, z_guess: np.ndarray, period_guess_s: float, phase_index: int,
                        tolerance: float = 1e-10, max_iterations: int = 25) -> PeriodicOrbit:
    """Newton shooting from (z_guess, period_guess_s); the phase condition fixes z[phase_index]."""
    n = len(z_guess)
    flow = flow_with_sensitivities(rhs, n)
    z0, period = np.array(z_guess, dtype=float), float(period_guess_s)
    section = z0[phase_index]
    residual_norm = math.inf
    for iteration in range(1, max_iterations + 1):
        end, d_end_d_z0, d_end_d_t = (np.array(m, dtype=float) for m in flow(z0, period))
        end = end.ravel()
        residual = np.concatenate([end - z0, [z0[phase_index] - section]])
        residual_norm = float(np.linalg.norm(residual))
        if residual_norm < tolerance:
            multipliers = np.linalg.eigvals(d_end_d_z0)
            order = np.argsort(-np.abs(multipliers))
            return PeriodicOrbit(z0, period, d_end_d_z0, multipliers[order], iteration, residual_norm)
        jacobian = np.zeros((n + 1, n + 1))
        jacobian[:n, :n] = d_end_d_z0 - np.eye(n)
        jacobian[:n, n] = d_end_d_t.ravel()
        jacobian[n, phase_index] = 1.0
        try:
            delta = np.linalg.solve(jacobian, -residual)
        except np.linalg.LinAlgError as error:
            raise NoPeriodicOrbit(f"singular shooting Jacobian at iteration {iteration}") from error
        z0, period = z0 + delta[:n], period + delta[n]
        if not np.all(np.isfinite(z0)) or not 0 < period < 1e3:
            raise NoPeriodicOrbit(f"Newton diverged at iteration {iteration} (T = {period:.3g})")
    raise NoPeriodicOrbit(f"no convergence in {max_iterations} iterations (residual {residual_norm:.3g})")


# ----------------------------------------------------------------------------- single oscillator


def oscillator_rhs(mu: float, alpha: float, beta: float, omega: float, printed: bool = False) -> ca.Function:
    """(x, y) -> (xdot, ydot) of one oscillator: corrected eq. (7), or as printed."""
    z = ca.SX.sym("z", 2)
    equation = hopf_as_printed if printed else hopf
    dx, dy = equation(z[0], z[1], mu, alpha, beta, omega)
    return ca.Function("oscillator", [z], [ca.vertcat(dx, dy)])


def jacobian_eigenvalues_at_origin(rhs: ca.Function) -> np.ndarray:
    z = ca.SX.sym("z", 2)
    jacobian = ca.Function("origin_jacobian", [z], [ca.jacobian(rhs(z), z)])
    return np.linalg.eigvals(np.array(jacobian([0.0, 0.0]), dtype=float))


def simulate(rhs: ca.Function, z0: np.ndarray, duration_s: float, n_samples: int = 2) -> np.ndarray:
    """States at n_samples equally spaced times over [0, duration_s] (CVODES), shape (n_samples, n)."""
    n = len(z0)
    z = ca.SX.sym("z", n)
    grid = np.linspace(0.0, duration_s, n_samples)
    integrator = ca.integrator("sim", "cvodes", {"x": z, "ode": rhs(z)}, 0.0, grid,
                               {"abstol": 1e-10, "reltol": 1e-10, "max_num_steps": 2_000_000})
    return np.array(integrator(x0=z0)["xf"], dtype=float).T


# ----------------------------------------------------------------------------- network


def network_rhs_function(params: CpgParameters, coefficient_override: np.ndarray | None = None) -> ca.Function:
    """z (36,) -> zdot (36,) of the network for fixed numeric parameters."""
    p = numeric_coefficients(params) if coefficient_override is None else coefficient_override
    z = ca.SX.sym("z", N_NETWORK_STATES)
    return ca.Function("network", [z], [casadi_functions()["cpg_network_rhs"](z, p)])


def network_orbit(params: CpgParameters) -> PeriodicOrbit:
    """Shooting for the 36-state network from its gait pattern; the section fixes whichever of hip 1's x and y
    is nearer zero there (the one crossing fastest: at an extremum the flow is tangent to the section)."""
    guess = numeric_pattern(params)[:N_NETWORK_STATES]
    section = 1 if abs(guess[1]) <= abs(guess[0]) else 0
    return find_periodic_orbit(network_rhs_function(params), guess, 2 * math.pi / params.omega_rad_per_s,
                               phase_index=section)


def body_layer_largest_modulus(orbit: PeriodicOrbit) -> float:
    """Largest non-trivial |multiplier| of the body layer alone.

    The hips receive nothing from the limb layer, so the monodromy is block-triangular and the
    hip block's eigenvalues are the body layer's multipliers.
    """
    hips = [i for o in range(0, N_NETWORK_STATES // 2, 3) for i in (2 * o, 2 * o + 1)]
    moduli = np.abs(np.linalg.eigvals(orbit.monodromy[np.ix_(hips, hips)]))
    moduli = np.delete(moduli, int(np.argmin(np.abs(moduli - 1.0))))
    return float(np.max(moduli))
