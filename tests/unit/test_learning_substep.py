"""The learner's-view sub-step comparison (bench/learning_substep.py): its error measures on crafted episodes,
and the committed study's verdicts following from its own numbers."""

from __future__ import annotations

import json

import numpy as np
import pytest

from bench import learning_substep as ls


def _episodes(rewards: list[list[float]], ends: list[str], offset: float = 0.0) -> ls.Episodes:
    observations = [np.arange(len(r) + 1, dtype=float)[:, None] * np.ones((1, 3)) + offset for r in rewards]
    return ls.Episodes([np.array(r) for r in rewards], observations, ends)


def test_identical_episodes_have_no_error():
    run = _episodes([[1.0, 2.0, 0.5], [0.0, -1.0, 3.0]], ["truncated", "truncated"])
    c = ls.compare("s", 2e-3, 0.5e-3, run, run)
    assert (c.reward_error, c.return_error, c.observation_error, c.differing_ends) == (0.0, 0.0, 0.0, 0)
    assert np.isnan(c.return_rank_correlation)        # two sequences are too few to rank


def test_the_observation_error_is_the_worst_component_against_its_own_spread():
    reference = _episodes([[1.0, 2.0], [0.0, 1.0]], ["truncated", "truncated"])
    run = _episodes([[1.0, 2.0], [0.0, 1.0]], ["truncated", "truncated"])
    for observations in run.observations:
        observations[:, 2] += 0.1                      # one component off by 0.1, the others exact
    c = ls.compare("s", 2e-3, 0.5e-3, run, reference)
    spread = np.concatenate(reference.observations)[:, 2].std()
    assert c.observation_error == pytest.approx(0.1 / spread)


def test_a_reward_error_is_measured_against_the_reward_spread():
    reference = _episodes([[1.0, 3.0], [-1.0, 1.0]], ["truncated", "truncated"])     # rewards' std: sqrt(2)
    run = _episodes([[1.1, 3.1], [-0.9, 1.1]], ["truncated", "truncated"])
    c = ls.compare("s", 2e-3, 0.5e-3, run, reference)
    assert c.reward_error == pytest.approx(0.1 / np.sqrt(2.0))
    assert c.return_error == pytest.approx(0.2 / 4.0)                                # returns 4 and 0


def test_a_flipped_end_is_counted_and_its_terminal_reward_left_out_of_the_reward_error():
    reference = _episodes([[1.0, 2.0, -10.0], [0.0, 1.0, 2.0]], ["joint torque at step 3", "truncated"])
    run = _episodes([[1.0, 2.0, 0.5], [0.0, 1.0, 2.0]], ["truncated", "truncated"])
    c = ls.compare("s", 2e-3, 0.5e-3, run, reference)
    assert c.differing_ends == 1
    assert c.reward_error == 0.0                      # the -10 of the safety event is not a shaping error
    assert c.return_error == 0.0                      # returns compared over the sequences that end alike


def test_a_coarser_step_must_not_flip_more_ends_than_the_default():
    default = ls.Comparison("s", 1e-3, 0.5e-3, 0.0, 0.0, 1.0, 0.0, differing_ends=1)
    assert default.good_for_training(default) is None                    # the status quo: reported only
    coarse = ls.Comparison("s", 2e-3, 0.5e-3, 0.01, 0.01, 1.0, 0.0, differing_ends=2)
    assert not coarse.good_for_training(default)
    assert ls.Comparison("s", 2e-3, 0.5e-3, 0.01, 0.01, 1.0, 0.0, 1).good_for_training(default)
    assert not ls.Comparison("s", 2e-3, 0.5e-3, ls.TOLERANCE * 1.01, 0.0, 1.0, 0.0, 0).good_for_training(default)
    assert not ls.Comparison("s", 2e-3, 0.5e-3, 0.0, 0.0, 1.0, ls.TOLERANCE * 1.01, 0).good_for_training(default)
    assert not ls.Comparison("s", 2e-3, 0.5e-3, 0.0, 0.0, float("nan"), 0.0, 0).good_for_training(default)


def test_the_committed_study_covers_every_learning_scenario_and_its_verdicts_follow_from_its_numbers():
    study = json.loads(ls.RESULTS.read_text())
    rows = [ls.comparison_of(row) for row in study["comparisons"]]
    assert {r.scenario for r in rows} == {p.stem for p in ls.learning_scenarios()}
    defaults = {r.scenario: r for r in rows if r.sub_step_s == pytest.approx(2 * r.reference_sub_step_s)}
    assert len(defaults) == len({r.scenario for r in rows})
    for row, saved in zip(rows, study["comparisons"], strict=True):
        assert row.good_for_training(defaults[row.scenario]) == saved["good_for_training"], row.scenario

