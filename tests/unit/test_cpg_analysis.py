"""The shooting / Floquet code against closed forms, and able to report instability."""

from __future__ import annotations

import math

import numpy as np
import pytest

from components.cpg import analysis
from components.cpg.equations import CpgParameters


def test_soft_oscillator_multiplier_matches_closed_form():
    # non-trivial Floquet multiplier of a Hopf oscillator: exp(-2 alpha mu^2 T) (issue #2, check 2)
    rhs = analysis.oscillator_rhs(mu=1.0, alpha=1.0, beta=1.0, omega=3.14)
    orbit = analysis.find_periodic_orbit(rhs, np.array([1.5, 0.0]), 1.8, phase_index=1)
    expected = math.exp(-2 * 2 * math.pi / 3.14)
    assert expected == pytest.approx(0.0182785, rel=1e-5)
    assert orbit.largest_other_modulus == pytest.approx(expected, rel=1e-6)
    assert abs(orbit.trivial_multiplier - 1) < 1e-8
    assert orbit.period_s == pytest.approx(2 * math.pi / 3.14, abs=1e-8)
    assert np.hypot(*orbit.state0) == pytest.approx(1.0, abs=1e-9)


def test_printed_equation_has_no_periodic_orbit():
    rhs = analysis.oscillator_rhs(1.0, 100.0, 100.0, 3.14, printed=True)
    eigenvalues = analysis.jacobian_eigenvalues_at_origin(rhs)
    np.testing.assert_allclose(sorted(eigenvalues.real), [100 - 3.14, 100 + 3.14])
    assert np.all(eigenvalues.imag == 0)
    with pytest.raises(analysis.NoPeriodicOrbit):
        analysis.find_periodic_orbit(rhs, np.array([1.0, 0.0]), 2.0, phase_index=1)


@pytest.mark.parametrize("gait", ["tripod", "quadruped"])
def test_network_orbit_is_stable(gait):
    orbit = analysis.network_orbit(CpgParameters(gait=gait))
    assert abs(orbit.trivial_multiplier - 1) < 1e-6
    assert orbit.stable
    # the slowest mode is the limb layer's (time constant ~52 s at k = 0.1; DESIGN.md "tens of seconds")
    time_constant_s = -orbit.period_s / math.log(orbit.largest_other_modulus)
    assert 20 < time_constant_s < 100


def test_negative_coupling_is_unstable():
    orbit = analysis.network_orbit(CpgParameters(k_coupling=-0.1))
    assert not orbit.stable and orbit.largest_other_modulus > 1.5


def test_body_layer_multiplier_follows_the_graph_laplacian():
    # ring: lambda2 = 1 -> exp(-k T / r); all pairs: lambda2 = 6 -> exp(-6 k T / r)
    for topology, lambda2 in (("paper", 1.0), ("all", 6.0)):
        orbit = analysis.network_orbit(CpgParameters(topology=topology))
        radius = float(np.mean(np.hypot(orbit.state0[0::6], orbit.state0[1::6])))
        expected = math.exp(-0.1 * lambda2 * orbit.period_s / radius)
        assert analysis.body_layer_largest_modulus(orbit) == pytest.approx(expected, rel=1e-4)
