"""The leg-mapping FMU (stroke-and-gaits issue, item 1): its verification passes (Pinocchio against its foot
targets, straight strokes, refusals); with the joint mapping, CPG -> leg_mapping -> robot is the run CPG -> robot
gives, number for number; with the Cartesian mapping an out-of-reach stroke stops the run with the leg named."""

from __future__ import annotations

import numpy as np
import pytest

from components.errors import HexapodError
from components.leg_mapping.verification import all_checks, fmu_outputs, random_signals
from cosim.run import run_scenario
from cosim.scenario import parse_scenario
from cosim.system import resolve

SCENARIO = """
name = "legs_{mapping}"
[experiment]
stop = {stop}
step = 0.01
[components.cpg]
fmu = "cpg"
inputs = {{ gait = 0, mu = 2.0, phi_hk = 1.5707963267948966, mu_body = {mu_body}, omega = 3.14 }}
{legs}
[components.robot]
fmu = "robot"
terrain = "up_slope_10deg"
{connections}
"""
THROUGH_LEGS = ("[components.legs]\nfmu = \"leg_mapping\"\nparameters = {{ mapping = {mapping} }}",
                "[[connections]]\nfrom = \"cpg.signals\"\nto = \"legs.signals\"\n"
                "[[connections]]\nfrom = \"legs.q_ref\"\nto = \"robot.q_ref\"")
DIRECT = ("", "[[connections]]\nfrom = \"cpg.q_ref\"\nto = \"robot.q_ref\"")


@pytest.fixture(scope="module")
def legs_fmu_path():
    from components.registry import component

    return component("leg_mapping").build().path


def _scenario(mapping: int | None, stop: float = 3.0, mu_body: float = 1.0, algorithm: str = "gauss-seidel"):
    legs, connections = DIRECT if mapping is None else THROUGH_LEGS
    text = SCENARIO.format(mapping=mapping, stop=stop, mu_body=mu_body, legs=legs.format(mapping=mapping),
                           connections=connections)
    return parse_scenario(text.replace("step = 0.01", f"step = 0.01\nalgorithm = \"{algorithm}\""), "<test>")


def test_the_verification_passes(legs_fmu_path, robot_fmu_path):
    checks = all_checks(legs_fmu_path, fmus={"robot": robot_fmu_path})
    assert len(checks) == 6 and all(c.passed for c in checks), [c.name for c in checks if not c.passed]


def test_the_fmu_computes_the_equations(legs_fmu_path):
    """The FMU's C (generated from equations.py) against the same CasADi functions in Python: the plumbing
    (value references, parameter passing, output order)."""
    from components.leg_mapping.equations import CartesianStroke, casadi_functions

    signals, stroke = random_signals(50, seed=9), CartesianStroke.like_joint_mapping()
    q, targets, margins = fmu_outputs(legs_fmu_path, signals, {"mapping": 1})
    for n, row in enumerate(signals):
        expected = casadi_functions()["legs_cartesian"](row, stroke.half_stroke_m, stroke.lift_m)
        assert np.array_equal(q[n], np.array(expected[0]).ravel())
        assert np.array_equal(targets[n], np.array(expected[1]).ravel())
        assert np.array_equal(margins[n], np.array(expected[2]).ravel())


def test_through_the_joint_mapping_the_run_is_the_direct_one(cpg_fmu_path, robot_fmu_path, legs_fmu_path):
    direct = run_scenario(resolve(_scenario(None)), log=False).main_metrics
    through = run_scenario(resolve(_scenario(0)), log=False).main_metrics
    assert through.distance_m == direct.distance_m and through.mechanical_energy_j == direct.mechanical_energy_j
    cartesian = run_scenario(resolve(_scenario(1)), log=False).main_metrics
    assert cartesian.distance_m != direct.distance_m                  # the mapping parameter reaches the FMU


def test_a_stroke_out_of_reach_stops_the_run_naming_the_leg(cpg_fmu_path, robot_fmu_path, legs_fmu_path):
    """mu_body 3.2 asks the hips for a 15.7 cm half stroke: beyond the corner legs' reach."""
    with pytest.raises(HexapodError, match="leg [1-6]'s foot target .* is out of reach by"):
        run_scenario(resolve(_scenario(1, stop=2.0, mu_body=3.2)), log=False)


def test_under_jacobi_the_leg_mapping_adds_a_step_of_delay(cpg_fmu_path, robot_fmu_path, legs_fmu_path):
    """The README's caveat: Gauss-Seidel steps CPG, leg mapping, robot in order (the same run as direct), Jacobi
    gives every FMU the others' previous outputs (one more step between the CPG and the robot: another run)."""
    direct = run_scenario(resolve(_scenario(None, stop=2.0, algorithm="jacobi")), log=False).main_metrics
    through = run_scenario(resolve(_scenario(0, stop=2.0, algorithm="jacobi")), log=False).main_metrics
    assert through.distance_m != direct.distance_m
