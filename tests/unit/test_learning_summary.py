"""The learning benchmark's summary and table on made-up runs (learning-rigor issue, item 6): what a learner's row
says follows from its curves, a learner that never gets there reads "never", runs of two budgets are refused, and
the reference search's action mapping wraps the phase and clips the rest."""

from __future__ import annotations

import math

import pytest

from bench import learning_experiments as experiments
from bench.learning_reference import _values


def _run(seed: int, scores: list[float], task: str = "flat_omega3.14", learner: str = "ours") -> dict:
    episodes = [{"episode": k + 1, "training": {"termination": "joint torque" if k == 0 else ""},
                 "evaluation": {"completed": True, "settled_velocity_cm_per_s": v, "lateral_drift_cm": -2.0 * seed,
                                "heading_change_deg": 3.0,
                                "action_spread": {"cpg.mu": {"sd": 0.1, "step_change": 0.25},
                                                  "cpg.phi_hk": {"sd": 0.2, "step_change": math.pi / 2}}}}
                for k, v in enumerate(scores)]
    return {"task": task, "learner": learner, "seed": seed, "episodes": episodes, "episodes_budget": len(scores)}


def test_a_learner_row_follows_from_its_curves():
    runs = [_run(1, [1, 9, 9.6, 9.7, 9.8]), _run(2, [1, 2, 9.6, 9.6, 9.6]), _run(3, [9.6, 1, 1, 9.6, 9.6])]
    row = experiments.learner_summary(runs, reference_cm_per_s=10.0)
    assert row["episodes"] == 5 and row["reached"] == 3 and row["stayed"] == 2      # seed 3 dips at 2, stays 2
    assert row["episodes_to_level"]["median"] == 3                                  # 3, 3, 1
    assert row["stays_from_level"]["median"] == 3                                   # 3, 3, never (6)
    assert row["final_cm_per_s"]["median"] == pytest.approx(9.6)    # means of the last three: 9.7, 9.6, 6.73
    assert row["final_cm_per_s"]["median_low"] == pytest.approx((1 + 9.6 + 9.6) / 3)
    assert row["training_episodes_ending_on_torque"] == 3 and row["training_episodes"] == 15
    assert row["final_largest_step_change"] == [pytest.approx(0.25)] * 3             # pi/2 of 2 pi, 0.25 of 2.5
    assert row["final_lateral_drift_cm"] == [-2.0, -4.0, -6.0]


def test_a_learner_that_never_gets_there_reads_never():
    row = experiments.learner_summary([_run(1, [1, 1, 1]), _run(2, [2, 2, 2])], reference_cm_per_s=10.0)
    summary = {"level": 0.95, "tasks": {"flat_omega3.14": {
        "reference_cm_per_s": 10.0, "reference_action": {"cpg.mu": 2.0, "cpg.phi_hk": 1.5},
        "default_cm_per_s": 8.0, "default_fraction": 0.8, "best_return_cm_per_s": 9.9, "learners": {"ours": row}}}}
    table = experiments.markdown_table(summary)
    assert "| ours | 2 | 1.50 [1.00, 2.00] | 0.15 [0.10, 0.20] | never (0) | never (0) |" in table
    assert "never (0 of 2)" in experiments.overview_table(summary)


def test_runs_of_two_budgets_are_not_summarised_together():
    with pytest.raises(ValueError, match="runs of \\[3, 4\\] episodes"):
        experiments.learner_summary([_run(1, [1, 1, 1]), _run(2, [1, 1, 1, 1])], reference_cm_per_s=10.0)


def test_the_search_wraps_the_phase_and_clips_the_amplitude():
    values = _values("flat_omega3.14", [1.2, 1.1])             # mu past its top, phi_hk 0.1 past +pi
    assert values["cpg.mu"] == 3.0
    assert values["cpg.phi_hk"] == pytest.approx(-math.pi + 0.1 * math.pi)


def _summary(row: dict) -> dict:
    return {"level": 0.95, "tasks": {"flat_omega3.14": {
        "reference_cm_per_s": 10.0, "reference_action": {"cpg.mu": 2.0, "cpg.phi_hk": 1.5},
        "default_cm_per_s": 8.0, "default_fraction": 0.8, "best_return_cm_per_s": 9.9, "learners": {"ours": row}}}}


def test_the_table_says_reached_and_stayed_apart_and_never_only_where_no_seed_got_there():
    runs = [_run(1, [1, 9, 9.6, 9.7, 9.8]), _run(2, [1, 2, 9.6, 9.6, 9.6]), _run(3, [9.6, 1, 1, 9.6, 9.6])]
    row = experiments.learner_summary(runs, reference_cm_per_s=10.0)
    table = experiments.markdown_table(_summary(row))
    assert "| 3 [1, 3] (3) | 3 [3, 6] (2) |" in table                       # reached 3 seeds, stayed 2
    assert "| 3 [3, 6] (2 of 3) |" in experiments.overview_table(_summary(row))   # the overview's stay column
    mostly_never = [_run(1, [1, 1, 9.6, 9.6, 9.6]), _run(2, [1, 1, 1, 1, 1]), _run(3, [2, 2, 2, 2, 2])]
    row = experiments.learner_summary(mostly_never, reference_cm_per_s=10.0)
    assert row["stays_from_level"]["median"] == 6
    line = next(r for r in experiments.markdown_table(_summary(row)).splitlines() if r.startswith("| ours |"))
    assert line.split("|")[6].strip() == "6 [3, 6] (1)"            # one seed stayed: an interval, not "never"
