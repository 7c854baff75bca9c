"""Gait tables against the paper (Table 4, Fig. 4) and the leg naming."""

from __future__ import annotations

import numpy as np
import pytest

from components.cpg.gaits import GAITS
from components.legs import joint_index


@pytest.mark.parametrize("gait", GAITS, ids=[g.name for g in GAITS])
def test_the_cpg_fmu_lifts_each_knee_for_one_minus_the_duty_factor(gait, cpg_fmu_path):
    """Measured on the FMU's q_ref over two cycles: the share of time a knee is lifted above its offset."""
    from components.cpg.fmu import MAPPING
    from components.fmi3.importer import FmuInstance

    knees = [joint_index(leg, 2) for leg in range(1, 7)]
    lifted = []
    with FmuInstance(cpg_fmu_path) as cpg:
        cpg.initialize(0.0, {"gait": gait.index})
        for n in range(1, 401):                                   # 4 s = two cycles at omega = 3.14 rad/s
            cpg.do_step_to(n * 0.01)
            lifted.append(cpg.get("q_ref")[knees] > np.array(MAPPING.offset_rad)[knees] + 1e-6)
    measured = 1.0 - np.mean(lifted, axis=0)
    # the swing window is a cos-shaped bump, so a knee is up exactly while its oscillator is in the window
    np.testing.assert_allclose(measured, gait.duty_factor, atol=0.02)
