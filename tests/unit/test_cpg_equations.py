"""Invariants of the CasADi CPG equations and the output shaping."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from components.cpg.equations import (
    N_NETWORK_STATES,
    CpgParameters,
    JointMapping,
    casadi_functions,
    hip_signal,
    numeric_coefficients,
    numeric_pattern,
    swing_window,
)


def _run(params: CpgParameters, z: np.ndarray, seconds: float, h: float = 1e-3) -> np.ndarray:
    step = casadi_functions()["cpg_step"]
    p = numeric_coefficients(params)
    for _ in range(int(round(seconds / h))):
        z = np.array(step(z, p, h), dtype=float).ravel()
    return z


def test_amplitudes_converge_to_mu_from_a_small_start():
    # Hopf limit cycle radius = mu (body 1, limb 2; Sec. 3.2); alpha = 100 locks them within ~0.1 s
    params = CpgParameters()
    z = numeric_pattern(params) * 0.1
    z[N_NETWORK_STATES] = 0.5
    z = _run(params, z, 1.0)
    radii = np.hypot(z[0:36:2], z[1:36:2])
    # coupling pushes radii slightly outward: r^2 = mu^2 + d k / (alpha r), d = number of sources
    np.testing.assert_allclose(radii[0::3], 1.0, atol=2e-3)
    np.testing.assert_allclose(radii[1::3], 2.0, atol=2e-3)
    np.testing.assert_allclose(radii[2::3], 2.0, atol=2e-3)


def test_pattern_rotates_at_omega():
    params = CpgParameters()
    z0 = numeric_pattern(params)
    z = _run(params, z0, 1.0)  # about half a period: the hip turns by omega * 1 s = 3.14 rad
    angle = math.atan2(z[1], z[0]) - math.atan2(z0[1], z0[0])
    assert angle == pytest.approx(params.omega_rad_per_s * 1.0, abs=1e-6)


def test_hip_signal_is_x_at_duty_one_half():
    for psi in np.linspace(-math.pi, math.pi, 37):
        x, y = 1.3 * math.cos(psi), 1.3 * math.sin(psi)
        assert float(ca.evalf(hip_signal(ca.DM(x), ca.DM(y), math.pi / 2))) == pytest.approx(x, abs=1e-12)


@pytest.mark.parametrize("duty", [0.5, 0.75, 5 / 6])
def test_hip_forward_sweep_lasts_the_swing_share(duty):
    half_width = math.pi * (1 - duty)
    psi = np.linspace(-math.pi, math.pi, 20001)
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    shaped = ca.Function("hip_signal", [x, y], [hip_signal(x, y, half_width)]).map(psi.size)
    signal = np.asarray(shaped(np.cos(psi)[None, :], np.sin(psi)[None, :])).ravel()   # the same expression, mapped
    rising = np.diff(signal) > 0
    assert rising.mean() == pytest.approx(1 - duty, abs=1e-3)
    assert np.max(np.abs(np.diff(signal))) < 1e-3  # continuous, also across psi = +-pi
    assert signal.max() == pytest.approx(1.0, abs=1e-6) and signal.min() == pytest.approx(-1.0, abs=1e-6)


def test_swing_window_is_zero_in_stance_and_continuous():
    half_width = math.pi / 4
    angles = np.linspace(-math.pi, math.pi, 4001)
    values = np.array([float(ca.evalf(swing_window(ca.DM(a), half_width))) for a in angles])
    assert np.all(values[np.abs(angles) >= half_width] <= 1e-12)
    assert np.all(values[np.abs(angles) < half_width * 0.99] > 0)
    assert np.max(np.abs(np.diff(values))) < 5e-3


def test_knee_lifts_only_while_the_hip_swings_forward():
    # phi_hk = 90 deg puts the knee's swing window on the hip's forward sweep (README, mapping)
    params = CpgParameters()
    signals = casadi_functions()["cpg_signals"]
    z = numeric_pattern(params)
    step = casadi_functions()["cpg_step"]
    p = numeric_coefficients(params)
    previous_hip, samples = None, []
    for _ in range(2002):
        q = np.array(signals(z), dtype=float).ravel()
        if previous_hip is not None:
            samples.append((q[0] - previous_hip, q[1]))
        previous_hip = q[0]
        z = np.array(step(z, p, 1e-3), dtype=float).ravel()
    samples = np.array(samples)
    lifting = samples[:, 1] > 1e-2
    assert np.all(samples[lifting, 0] > 0)  # hip moving forward whenever the knee is clearly lifted
    assert 0.45 < lifting.mean() < 0.5       # lifted for (nearly) half of the tripod cycle
    assert np.all(samples[samples[:, 0] < -1e-4, 1] < 1e-3)  # retracting hip: foot down


def test_left_and_right_hips_sweep_forward_with_opposite_signs():
    gains = JointMapping().gain_rad
    assert [gains[3 * (leg - 1)] > 0 for leg in range(1, 7)] == [True, True, True, False, False, False]


def test_the_transition_rate_limit_is_the_servos_no_load_speed():
    """components/cpg/fmu.py's default, named for the robot's servo (AX-12A at 7.4 V, components/robot/servo.py)."""
    from components.cpg.fmu import TRANSITION_RATE_LIMIT_RAD_PER_S
    from components.robot.servo import ServoParameters

    assert TRANSITION_RATE_LIMIT_RAD_PER_S == round(ServoParameters().no_load_speed_rad_per_s, 2)
