"""Learning without a co-simulation: circular means of actions, Table 6's reward terms by hand."""

from __future__ import annotations

import numpy as np
import pytest


def test_a_phase_near_plus_minus_pi_averages_on_the_circle():
    """Mean actions in summaries: 179 deg and -179 deg average to 180 deg (the arithmetic mean would say 0)."""
    import math

    from learning.config import PAPER_ACTIONS, LearningConfig
    from learning.env import mean_action_values

    config = LearningConfig(actions=PAPER_ACTIONS)
    phase = PAPER_ACTIONS[1]
    actions = [np.array([0.0, phase.normalized(math.radians(degrees))]) for degrees in (179.0, -179.0)]
    mean = mean_action_values(config, actions)
    assert abs(abs(mean["cpg.phi_hk"]) - math.pi) < 1e-9
    assert mean["cpg.mu"] == pytest.approx(1.75)        # a plain range: the arithmetic mean, the middle of 0.5..3


def test_reward_terms_of_excess_and_slope_by_hand():
    """The Table 6 excess costs and the slope's share of the pitch cost, on two readings made up here (the env
    test above never exceeds a limit, and runs on flat ground)."""
    from learning.config import RewardConfig, SafetyConfig
    from learning.features import Reading, reward_terms

    def reading(x: float, work: float, tau_peak: np.ndarray, qdot_peak: np.ndarray, pitch: float) -> Reading:
        return Reading(0.0, np.array([x, 0.0, 0.1]), 0.1, np.zeros(3), np.zeros(3), np.array([0.02, pitch, 0.0]),
                       np.zeros(18), np.zeros(18), work, 2.0 * work, qdot_peak, tau_peak, 0.05, np.zeros(2), False,
                       np.zeros(6))

    safety, reward = SafetyConfig(max_joint_speed_rad_per_s=4.0, max_joint_torque_nm=1.0), RewardConfig()
    tau, qdot = np.full(18, 0.5), np.full(18, 1.0)
    tau[4], qdot[7] = 1.3, 4.5                                  # 0.3 N.m and 0.5 rad/s over the limits
    slope = np.radians(10.0)
    before = reading(0.0, 1.0, np.zeros(18), np.zeros(18), -slope)
    after = reading(0.02, 1.5, tau, qdot, -slope + 0.01)        # climbing, pitched 0.01 rad against the slope
    terms = reward_terms(before, after, before, slope, reward, safety, terminated=False)
    assert terms.progress == pytest.approx(10.0 * 0.02)
    assert terms.energy == pytest.approx(-0.05 * (0.5 + 1.0))
    assert terms.torque == pytest.approx(-(0.3**2)) and terms.joint_speed == pytest.approx(-(0.5**2))
    assert terms.orientation == pytest.approx(-(0.02**2 + 0.01**2))     # pitch relative to the slope
    assert terms.terminal == 0.0
    assert reward_terms(before, after, before, slope, reward, safety, terminated=True).terminal == -10.0
