"""What a learning curve says, and what several seeds say together: the first episode at a level, the episode
from which a curve stays there, and the median and interquartile mean (IQM) over seeds with a percentile-bootstrap
95 % interval (the method of rliable, Agarwal et al. 2021, for one task).

A curve here is one number per point of evaluation, the first one first: in the benchmark a block of training steps
(the greedy episode's score at its end), so "episode" below counts those points. A learner that
never reaches (or never stays at) the level is censored: `censored_episodes` gives it the budget plus one, so it
ranks behind every learner that got there and the interval still exists; the tables print how many seeds did.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

#: Bootstrap resamples of an interval (rliable's default).
BOOTSTRAP_REPS = 2000


def episodes_to(curve: Sequence[float], level: float) -> int | None:
    """The first episode (1-based) whose score reaches `level`, or None."""
    for episode, score in enumerate(curve, start=1):
        if score >= level:
            return episode
    return None


#: Episodes a stay must last to count as one: a curve that reaches the level only in its last episode or two has
#: not been seen to stay there (the budget cuts it off).
MIN_STAY = 3


def stays_from(curve: Sequence[float], level: float, min_stay: int = MIN_STAY) -> int | None:
    """The first episode from which every later score reaches `level`, if that is at least `min_stay` episodes
    before the end (counting itself); None otherwise."""
    first = None
    for episode, score in enumerate(curve, start=1):
        if score >= level:
            first = first or episode
        else:
            first = None
    return first if first is not None and len(curve) - first + 1 >= min_stay else None


def censored_episodes(episode: int | None, budget: int) -> int:
    """An episode count with "never" as budget + 1."""
    return budget + 1 if episode is None else episode


def iqm(values: Sequence[float]) -> float:
    """The mean of the middle half (scipy's trimmed mean at 25 %, as rliable computes it)."""
    from scipy.stats import trim_mean

    return float(trim_mean(np.asarray(values, dtype=float), proportiontocut=0.25))


@dataclass(frozen=True)
class SeedSummary:
    """A quantity over seeds: its median and IQM, each with a bootstrap 95 % interval."""

    n_seeds: int
    median: float
    median_low: float
    median_high: float
    iqm: float
    iqm_low: float
    iqm_high: float

    def as_dict(self) -> dict[str, float]:
        return dict(self.__dict__)


def over_seeds(values: Sequence[float], seed: int = 0, reps: int = BOOTSTRAP_REPS) -> SeedSummary:
    """Median and IQM of one value per seed, with percentile-bootstrap 95 % intervals over the seeds (resamples of
    the seeds with replacement, scipy's vectorised `bootstrap`; the method of rliable's `get_interval_estimates`
    for one task, which tests/unit/test_learning_stats.py compares it with). One seed gives an interval of zero
    width, which the tables mark as one seed."""
    from scipy.stats import bootstrap, trim_mean

    scores = np.asarray(values, dtype=float).ravel()
    if scores.size == 0:
        raise ValueError("no seeds to summarise")
    median, mean = float(np.median(scores)), iqm(scores)
    if scores.size == 1 or np.all(scores == scores[0]):
        return SeedSummary(scores.size, median, median, median, mean, mean, mean)
    ends = []
    for statistic in (np.median, lambda x, axis: trim_mean(x, 0.25, axis=axis)):
        result = bootstrap((scores,), statistic, n_resamples=reps, confidence_level=0.95, method="percentile",
                           vectorized=True, rng=np.random.default_rng(seed))
        ends.append((float(result.confidence_interval.low), float(result.confidence_interval.high)))
    (median_low, median_high), (iqm_low, iqm_high) = ends
    return SeedSummary(scores.size, median, median_low, median_high, mean, iqm_low, iqm_high)
