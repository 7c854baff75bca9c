"""The gait supervisor (gait-transition issue): alone (inputs in, selector out, hysteresis and dwell), and in the
closed loop robot -> supervisor -> CPG -> robot on the hill course."""

from __future__ import annotations

import math

import numpy as np

from components.supervisor.criterion import CLIMB, EASY, SupervisorParameters, SupervisorState, step
from cosim.master import step_order
from cosim.scenario import load_scenario
from tests.helpers import ROOT

HILL = ROOT / "scenarios" / "hill_course_supervised.toml"


def test_an_incline_needs_the_dwell_and_the_hysteresis_to_switch():
    p = SupervisorParameters()
    state = SupervisorState()
    gaits = [step(state, p, 0.08, (0.0, -math.radians(8.0), 0.0), 0.01).gait for _ in range(300)]
    assert set(gaits) == {p.easy_gait}                        # 3 s < min_dwell: still the easy gait
    gaits = [step(state, p, 0.03, (0.0, -math.radians(8.0), 0.0), 0.01).gait for _ in range(200)]
    assert gaits[-1] == p.climb_gait and state.mode == CLIMB
    # back between the thresholds (3.5 deg): no return however long
    gaits = [step(state, p, 0.08, (0.0, -math.radians(3.5), 0.0), 0.01).gait for _ in range(2000)]
    assert set(gaits) == {p.climb_gait}
    gaits = [step(state, p, 0.08, (0.0, -math.radians(1.0), 0.0), 0.01).gait for _ in range(500)]
    assert gaits[-1] == p.easy_gait and state.mode == EASY


def test_the_loop_is_stepped_cpg_robot_supervisor():
    """Gauss-Seidel breaks the cycle at the first declared FMU: the CPG uses the supervisor's outputs of the
    previous communication point, the supervisor the robot's of this one (hill_course_supervised.toml)."""
    scenario = load_scenario(HILL)
    assert step_order([c.name for c in scenario.components], scenario.connections) == ["cpg", "robot", "supervisor"]


def test_the_heading_integral_stays_within_its_clamp_and_the_steer_recovers():
    """Anti-windup (an independent property, not the FMU's twin): held 0.79 rad off its heading for 80 s, the
    integral term never exceeds the steer limit, and once the error changes sign the steer changes sign within
    3 s (wound up, the integral of 80 s would hold it for tens of seconds)."""
    from components.supervisor.verification import DT_S, branch_inputs, distinct_parameters

    p, state = distinct_parameters(), SupervisorState()
    inputs = branch_inputs()
    t = np.arange(1, len(inputs) + 1) * DT_S
    steer = []
    for velocity, roll, pitch, yaw in inputs:
        steer.append(step(state, p, float(velocity), (float(roll), float(pitch), float(yaw)), DT_S).steer)
        assert abs(p.steer_integral_gain_per_rad_s * state.heading_integral) <= p.steer_limit + 1e-12
    steer = np.array(steer)
    held = (t > 100) & (t < 140)
    assert (steer[held] < 0).all()                           # yaw 1 rad left of the target: steer right
    flipped = np.flatnonzero((t > 140) & (steer > 0))
    assert flipped.size and t[flipped[0]] - 140 < 3.0
