"""The learning benchmark's summary and table on made-up runs (learning-rigor issue, item 6): what a learner's row
says follows from its curves, a learner that never gets there reads "never", runs of two budgets are refused, and
the reference search's action mapping wraps the phase and clips the rest."""

from __future__ import annotations

import math

import pytest

from bench import learning_experiments as experiments
from bench.learning_reference import _values


def _run(seed: int, scores: list[float], task: str = "flat_omega3.14", learner: str = "ours") -> dict:
    blocks = [{"block": k + 1, "training": {"episodes_ended": 3 if k == 0 else 1,
                                           "endings": {"joint torque": 2, "fall": 1} if k == 0 else {"completed": 1}},
               "evaluation": {"completed": True, "settled_velocity_cm_per_s": v, "lateral_drift_cm": -2.0 * seed,
                                "heading_change_deg": 3.0,
                                "action_spread": {"cpg.mu": {"sd": 0.1, "step_change": 0.25},
                                                  "cpg.phi_hk": {"sd": 0.2, "step_change": math.pi / 2}}}}
              for k, v in enumerate(scores)]
    return {"task": task, "learner": learner, "seed": seed, "blocks": blocks, "blocks_budget": len(scores),
            "block_steps": 200}


def test_a_learner_row_follows_from_its_curves():
    runs = [_run(1, [1, 9, 9.6, 9.7, 9.8]), _run(2, [1, 2, 9.6, 9.6, 9.6]), _run(3, [9.6, 1, 1, 9.6, 9.6])]
    row = experiments.learner_summary(runs, reference_cm_per_s=10.0)
    assert row["blocks"] == 5 and row["reached"] == 3 and row["stayed"] == 2      # seed 3 dips at 2, stays 2
    assert row["blocks_to_level"]["median"] == 3                                    # 3, 3, 1
    assert row["stays_from_level"]["median"] == 3                                   # 3, 3, never (6)
    assert row["final_cm_per_s"]["median"] == pytest.approx(9.6)    # means of the last three: 9.7, 9.6, 6.73
    assert row["final_cm_per_s"]["median_low"] == pytest.approx((1 + 9.6 + 9.6) / 3)
    assert row["training_episodes_ending_on_torque"] == 6 and row["training_episodes"] == 21   # (3 + 4) x 3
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
    with pytest.raises(ValueError, match="runs of \\[\\(3, 200\\), \\(4, 200\\)\\] \\(blocks, steps\\)"):
        experiments.learner_summary([_run(1, [1, 1, 1]), _run(2, [1, 1, 1, 1])], reference_cm_per_s=10.0)


def test_learners_of_two_budgets_are_not_put_in_one_table():
    thirty = experiments.learner_summary([_run(1, [1] * 30)], reference_cm_per_s=10.0)
    sixty = experiments.learner_summary([_run(1, [1] * 60, learner="cma_es")], reference_cm_per_s=10.0)
    experiments.require_one_budget("t", {"ours": thirty, "sb3_sac": thirty})
    with pytest.raises(ValueError, match="t: its learners ran different budgets \\[\\(30, 200\\), \\(60, 200\\)\\]"):
        experiments.require_one_budget("t", {"ours": thirty, "cma_es": sixty})


def test_an_episode_budget_file_is_named_not_a_key_error():
    old = {"task": "flat_extended", "learner": "ours", "seed": 2, "episodes": [], "episodes_budget": 30}
    with pytest.raises(ValueError, match="flat_extended/ours/seed2.json is a run of the episode budget"):
        experiments.learner_summary([old], reference_cm_per_s=10.0)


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


def test_the_reward_before_ablation_trains_on_the_old_reward_and_only_that(monkeypatch):
    """`ours_costs_at_events` is our DDPG on the same task with the reward as it was before the learning-rigor
    issue: the speed and torque costs at each task's Table 7 limits (so zero below them), torque weight 1, no yaw;
    everything else as `ours` gets it."""
    import dataclasses

    import learning.backends
    from bench.learners import RUNNERS
    from bench.learning_tasks import TASKS
    from learning.config import parse_learning

    given: dict[str, object] = {}

    class GivenError(Exception):
        pass

    def rollouts(env_fns):                       # the first thing run_ours builds from the scenario
        given["config"] = parse_learning(env_fns[0].args[0])
        raise GivenError

    monkeypatch.setattr(learning.backends, "LocalRollouts", rollouts)
    for t in TASKS.values():
        with pytest.raises(GivenError):
            RUNNERS["ours"](t, 1, 2)
        ours = given["config"]
        with pytest.raises(GivenError):
            RUNNERS["ours_costs_at_events"](t, 1, 2)
        before = given["config"]
        assert before.reward.cost_joint_torque_nm == before.safety.max_joint_torque_nm, t.name
        assert before.reward.cost_joint_speed_rad_per_s == before.safety.max_joint_speed_rad_per_s, t.name
        assert ours.reward.cost_joint_torque_nm < ours.safety.max_joint_torque_nm, t.name
        assert (before.reward.torque_cost, before.reward.yaw_in_orientation) == (1.0, False)
        assert dataclasses.replace(before, reward=ours.reward) == ours, t.name


def test_a_run_that_stops_early_writes_no_result(monkeypatch, tmp_path):
    """A SIGTERM or Ctrl-C ends a learner's training loop cleanly with fewer blocks than its budget (measured: a
    killed run of 30 blocks returned 8); `--run` must then exit non-zero and write nothing, or the driver would
    take the short run for a finished one and skip it next time."""
    from bench.learners import Run

    def short(t, seed, blocks):
        run = Run("ours", t.name, seed, 200)
        run.blocks = [{"block": 1}] * (blocks - 1)
        return run

    monkeypatch.setattr(experiments, "RESULTS_DIR", tmp_path)
    monkeypatch.setitem(experiments.RUNNERS, "ours", short)
    with pytest.raises(SystemExit, match="stopped after 29 of 30 blocks"):
        experiments.run_one("flat_omega3.14", "ours", 1, 30)
    assert not list(tmp_path.rglob("*.json"))
    monkeypatch.setitem(experiments.RUNNERS, "ours", lambda t, seed, blocks: short(t, seed, blocks + 1))
    assert experiments.run_one("flat_omega3.14", "ours", 1, 30).exists()
