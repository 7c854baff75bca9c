"""The learning benchmark's statistics on synthetic curves (learning-rigor issue, item 6): when a curve first reaches
a level and from when it stays there, the IQM, and the bootstrap intervals over seeds against a percentile
bootstrap written here."""

from __future__ import annotations

import numpy as np
import pytest

from bench.learning_stats import censored_episodes, episodes_to, iqm, over_seeds, stays_from


def test_first_reach_and_stay_on_a_curve_that_dips():
    curve = [1.0, 5.0, 9.0, 4.0, 9.0, 8.0, 9.5]            # reaches 8 at episode 3, dips at 4, stays from 5
    assert episodes_to(curve, 8.0) == 3
    assert stays_from(curve, 8.0) == 5
    assert episodes_to(curve, 8.0) != stays_from(curve, 8.0)


def test_a_curve_that_ends_below_the_level_never_stays():
    curve = [9.0, 9.0, 9.0, 7.9]
    assert episodes_to(curve, 8.0) == 1 and stays_from(curve, 8.0) is None


def test_the_level_itself_counts_and_an_empty_curve_reaches_nothing():
    assert episodes_to([7.0, 8.0, 8.0, 8.0], 8.0) == 2 and stays_from([7.0, 8.0, 8.0, 8.0], 8.0) == 2
    assert episodes_to([], 1.0) is None and stays_from([], 1.0) is None


def test_a_stay_cut_off_by_the_budget_is_not_one():
    """Reaching the level in the last two episodes is not staying there: MIN_STAY episodes are needed."""
    assert stays_from([1.0, 1.0, 1.0, 9.0, 9.0], 8.0) is None
    assert stays_from([1.0, 1.0, 9.0, 9.0, 9.0], 8.0) == 3
    assert stays_from([1.0, 1.0, 9.0, 9.0, 9.0], 8.0, min_stay=4) is None


def test_never_is_censored_at_the_budget_plus_one():
    assert censored_episodes(None, 30) == 31 and censored_episodes(12, 30) == 12


def test_iqm_is_the_mean_of_the_middle_half():
    values = [100.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, -50.0]   # sorted: -50 1 | 2 3 4 5 | 6 100: middle half 2..5
    assert iqm(values) == pytest.approx(np.mean([2.0, 3.0, 4.0, 5.0]))
    assert iqm(values) != pytest.approx(np.mean(values))
    skewed = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 100.0]     # a quarter off each end, not a fifth
    assert iqm(skewed) == pytest.approx(3.5)


def _percentile_bootstrap(values: np.ndarray, statistic: str, reps: int, rng: np.random.Generator
                          ) -> tuple[float, float]:
    """2.5 and 97.5 percentiles of the statistic over resamples of the seeds with replacement (vectorised)."""
    draws = np.sort(rng.choice(values, size=(reps, len(values)), replace=True), axis=1)
    cut = int(0.25 * len(values))                        # scipy's trim_mean at 25 %: this many off each end
    stats = np.median(draws, axis=1) if statistic == "median" else draws[:, cut:len(values) - cut].mean(axis=1)
    return float(np.percentile(stats, 2.5)), float(np.percentile(stats, 97.5))


def test_the_intervals_agree_with_a_percentile_bootstrap_written_here_and_with_rliable():
    """Our intervals (scipy's bootstrap) against a percentile bootstrap written here and against rliable's
    get_interval_estimates: their 95 % ends agree within the resampling noise (seven seeds)."""
    from rliable import library

    seeds = np.array([3.1, 7.9, 8.2, 8.4, 8.5, 8.6, 9.0])
    summary = over_seeds(seeds)
    assert summary.n_seeds == 7
    assert summary.median == pytest.approx(8.4) and summary.iqm == pytest.approx(iqm(seeds))
    np.random.seed(2)                               # rliable draws from numpy's global generator
    _, theirs = library.get_interval_estimates({"run": seeds.reshape(-1, 1)},
                                               lambda x: np.array([np.median(x), iqm(x.ravel())]), reps=500)
    rng = np.random.default_rng(1)
    for k, ((low, high), statistic) in enumerate((((summary.median_low, summary.median_high), "median"),
                                                 ((summary.iqm_low, summary.iqm_high), "iqm"))):
        ours_low, ours_high = _percentile_bootstrap(seeds, statistic, 20000, rng)
        assert low == pytest.approx(ours_low, abs=0.35) and high == pytest.approx(ours_high, abs=0.35)
        assert low == pytest.approx(theirs["run"][0][k], abs=0.35) and high == pytest.approx(theirs["run"][1][k],
                                                                                             abs=0.35)
        point = summary.median if statistic == "median" else summary.iqm
        assert low <= point <= high and high - low > 0.1


def test_identical_seeds_have_an_interval_of_zero_width():
    summary = over_seeds([5.0, 5.0, 5.0])
    assert (summary.median_low, summary.median_high, summary.iqm_low, summary.iqm_high) == (5.0, 5.0, 5.0, 5.0)


def test_one_seed_has_an_interval_of_zero_width_and_none_is_refused():
    summary = over_seeds([4.2])
    assert (summary.median_low, summary.median, summary.median_high) == (4.2, 4.2, 4.2)
    with pytest.raises(ValueError):
        over_seeds([])
