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
    """The Table 6 excess costs (from the reward's thresholds, not Table 7's), the slope's share of the pitch cost
    and the heading's, on two readings made up here (the env test above never exceeds a limit, and runs on flat
    ground)."""
    from learning.config import RewardConfig
    from learning.features import Reading, reward_terms

    def reading(x: float, work: float, tau_peak: np.ndarray, qdot_peak: np.ndarray, pitch: float,
                yaw: float = 0.0) -> Reading:
        return Reading(0.0, np.array([x, 0.0, 0.1]), 0.1, np.zeros(3), np.zeros(3), np.array([0.02, pitch, yaw]),
                       np.zeros(18), np.zeros(18), work, 2.0 * work, qdot_peak, tau_peak, 0.05, np.zeros(2), False,
                       np.zeros(6))

    reward = RewardConfig(joint_speed_cost=2.0, torque_cost=30.0, cost_joint_speed_rad_per_s=4.0,
                          cost_joint_torque_nm=1.0)
    tau, qdot = np.full(18, 0.5), np.full(18, 1.0)
    tau[4], qdot[7] = 1.3, 4.5                                  # 0.3 N.m and 0.5 rad/s over the cost thresholds
    slope = np.radians(10.0)
    before = reading(0.0, 1.0, np.zeros(18), np.zeros(18), -slope)
    after = reading(0.02, 1.5, tau, qdot, -slope + 0.01, yaw=3.0)   # climbing, pitched 0.01 rad against the slope
    terms = reward_terms(before, after, before, slope, reward, terminated=False)
    assert terms.progress == pytest.approx(10.0 * 0.02)
    assert terms.energy == pytest.approx(-0.05 * (0.5 + 1.0))
    assert terms.torque == pytest.approx(-30.0 * 0.3**2) and terms.joint_speed == pytest.approx(-2.0 * 0.5**2)
    assert terms.orientation == pytest.approx(-(0.02**2 + 0.01**2 + 3.0**2))   # pitch against the slope; heading
    assert terms.terminal == 0.0
    assert reward_terms(before, after, before, slope, reward, terminated=True).terminal == -10.0
    turned_past_pi = reading(0.02, 1.5, tau, qdot, -slope + 0.01, yaw=2 * np.pi - 0.1)   # -0.1 rad, wrapped
    assert reward_terms(before, turned_past_pi, before, slope, reward, False).orientation == pytest.approx(
        -(0.02**2 + 0.01**2 + 0.1**2))
    no_heading = RewardConfig(yaw_in_orientation=False)
    assert reward_terms(before, after, before, slope, no_heading, False).orientation == pytest.approx(
        -(0.02**2 + 0.01**2))


def test_table6_costs_start_below_table7_events():
    """The default cost thresholds are the servo's maxima, Table 7's events 1.25 x those: a period can pay the
    cost without ending the episode (the costs act before the limits)."""
    from learning.config import RewardConfig, SafetyConfig

    reward, safety = RewardConfig(), SafetyConfig()
    assert reward.cost_joint_torque_nm < safety.max_joint_torque_nm
    assert reward.cost_joint_speed_rad_per_s < safety.max_joint_speed_rad_per_s


# ---------------------------------------------------------------- bounds (issue 19, row 6)

_BOUND_CASES = [
    ({"learning.action_period": 1e-300}, "learning.action_period", "whole number (at least 1)"),
    ({"learning.action_period": 1e300}, "learning.action_period", "must be at most 3600"),
    ({"learning.action_period": 0.015}, "learning.action_period", "whole number (at least 1)"),
    ({"learning.episode_steps": 10**7}, "learning.episode_steps", "must be at most 1000000"),
    ({"learning.action_period": 3600.0, "learning.episode_steps": 300}, "learning.episode_steps",
     "steps per episode; at most 1e+08"),
    ({"learning.ddpg.buffer_size": 10**12}, "learning.ddpg.buffer_size", "must be at most 10000000"),
    ({"learning.ddpg.batch_size": 4096, "learning.ddpg.buffer_size": 1000}, "learning.ddpg.batch_size",
     "more than the replay buffer holds"),
    ({"learning.ddpg.updates_per_step": 10**6}, "learning.ddpg.updates_per_step", "must be at most 1000"),
    ({"learning.ddpg.actor_lr": 5.0}, "learning.ddpg.actor_lr", "must be at most 1"),
    ({"learning.reward.terminal": -1e9}, "learning.reward.terminal", "at most 1e+06 in magnitude"),
    ({"learning.safety.max_roll_rad": 4.0}, "learning.safety.max_roll_rad", "must be at most 3.14159"),
    ({"learning.reset.phase_noise_deg": 720.0}, "learning.reset.phase_noise_deg", "must be at most 180"),
]


@pytest.mark.parametrize("changes, key, message", _BOUND_CASES, ids=[c[1] + str(i) for i, c in enumerate(_BOUND_CASES)])
def test_learning_numbers_past_their_bounds_are_named(changes, key, message):
    from components.errors import ScenarioError
    from cosim.scenario import load_scenario, scenario_variant
    from learning.config import parse_learning
    from tests.helpers import LEARN_FLAT

    scenario = scenario_variant(load_scenario(LEARN_FLAT), changes)
    with pytest.raises(ScenarioError) as error:
        parse_learning(scenario)
    assert error.value.key_path == key and message in str(error.value), str(error.value)


def test_values_at_their_bounds_are_accepted():
    """The bounds are inclusive: each case above fails by its excess, not by a bound set too low."""
    from cosim.scenario import load_scenario, scenario_variant
    from learning.config import parse_learning
    from tests.helpers import LEARN_FLAT

    config = parse_learning(scenario_variant(load_scenario(LEARN_FLAT), {
        "learning.action_period": 3600.0, "learning.episode_steps": 277, "learning.ddpg.buffer_size": 10**7,
        "learning.ddpg.updates_per_step": 1000, "learning.reward.terminal": -1e6, "learning.safety.max_roll_rad":
        3.14159, "learning.reset.phase_noise_deg": 180.0, "learning.ddpg.actor_lr": 1.0}))
    assert config.action_period_s == 3600.0 and config.ddpg.buffer_size == 10**7


def test_every_upper_bound_is_enforced_at_its_key():
    """Each UPPER_BOUNDS entry (docs/scenarios.md prints them) refuses twice its bound, naming its key."""
    from components.errors import ScenarioError
    from cosim.scenario import load_scenario, scenario_variant
    from learning.config import UPPER_BOUNDS, parse_learning
    from tests.helpers import LEARN_FLAT

    base = load_scenario(LEARN_FLAT)
    for key, (bound, _) in UPPER_BOUNDS.items():
        scenario = scenario_variant(base, {f"learning.{key}": bound * 2})
        with pytest.raises(ScenarioError) as error:
            parse_learning(scenario)
        assert error.value.key_path == f"learning.{key}" and "must be at most" in str(error.value), key


def test_the_action_spread_of_phases_is_circular_and_its_steps_go_the_short_way():
    """sd = sqrt(-2 ln R) on the circle, by hand for two phases 2a apart (R = cos a); a phase alternating across
    +-pi changes by 0.2 rad a step, not by 2 pi - 0.2; a plain range by its own sd and |diff|."""
    import math

    from learning.config import PAPER_ACTIONS, LearningConfig
    from learning.env import action_spread_values

    config = LearningConfig(actions=PAPER_ACTIONS)
    mu, phase = PAPER_ACTIONS

    def actions(mus: list[float], phases: list[float]) -> list[np.ndarray]:
        return [np.array([mu.normalized(m), phase.normalized(p)]) for m, p in zip(mus, phases, strict=True)]

    a = 0.6
    spread = action_spread_values(config, actions([1.0, 2.0, 1.0, 2.0], [a, -a, a, -a]))
    assert spread["cpg.phi_hk"]["sd"] == pytest.approx(math.sqrt(-2 * math.log(math.cos(a))))
    assert spread["cpg.phi_hk"]["step_change"] == pytest.approx(2 * a)
    assert spread["cpg.mu"] == {"sd": pytest.approx(0.5), "step_change": pytest.approx(1.0)}
    across = action_spread_values(config, actions([1.0] * 4, [math.pi - 0.1, -math.pi + 0.1] * 2))
    assert across["cpg.phi_hk"]["step_change"] == pytest.approx(0.2)


def test_an_episode_record_wraps_the_heading_and_counts_the_terminal_reward():
    """Yaw 3.1 to -3.1 rad is a turn of +4.6 deg, not -355; the return is every term, the terminal one too."""
    import math

    from learning.config import PAPER_ACTIONS, LearningConfig
    from learning.env import EpisodeTotals
    from learning.features import REWARD_TERMS, Reading

    def reading(t: float, yaw: float) -> Reading:
        return Reading(t, np.array([0.0, 0.0, 0.1]), 0.1, np.zeros(3), np.zeros(3), np.array([0.0, 0.0, yaw]),
                       np.zeros(18), np.zeros(18), 0.0, 0.0, np.zeros(18), np.zeros(18), 0.05, np.zeros(2), False,
                       np.zeros(6))

    totals = EpisodeTotals(LearningConfig(actions=PAPER_ACTIONS))
    terms = dict.fromkeys(REWARD_TERMS, 0.0) | {"progress": 0.5, "terminal": -10.0}
    totals.add(terms, np.zeros(2), 1.0)
    summary = totals.summary(reading(0.0, 3.1), reading(1.0, -3.1), "joint torque")
    assert summary["heading_change_deg"] == pytest.approx(math.degrees(2 * math.pi - 6.2))
    assert summary["return"] == pytest.approx(-9.5) and summary["reward_terms"]["terminal"] == -10.0
