"""The learning benchmark's adapters on the hexapod (learning-rigor issue, item 6): every learner runs its budget of
episodes with a greedy episode after each, on a task shrunk to a few steps; the matched stable-baselines3 learners
train with our two learning rates; CMA-ES's greedy episode is its mean's fixed action; the result file holds what
the summary reads."""

from __future__ import annotations

import json

import numpy as np
import pytest

from bench.learners import LEARNERS, RUNNERS, sb3_model
from bench.learning_tasks import Task

TINY = {"learning.episode_steps": 3, "learning.ddpg.learning_starts": 3, "learning.ddpg.batch_size": 3,
        "learning.checkpoint_every": 100, "learning.action_period": 0.2}
TINY_TASK = Task("tiny_flat", "learn_tripod_flat", 3.14, changes=TINY)


@pytest.mark.parametrize("learner", LEARNERS)
def test_every_learner_runs_its_budget_with_a_greedy_episode_after_each(learner, tmp_path, cpg_fmu_path,
                                                                          robot_fmu_path):
    run = RUNNERS[learner](TINY_TASK, 2, 2, tmp_path / "train")
    assert [e["episode"] for e in run.episodes] == [1, 2]
    for record in run.episodes:
        training, evaluation = record["training"], record["evaluation"]
        assert training["steps"] == 3 and set(training["reward_terms"]) >= {"progress", "torque", "orientation"}
        given = training.get("step_rewards", training["return"])   # ours: the trainer's own sum of the rewards
        assert sum(training["reward_terms"].values()) == pytest.approx(given, rel=1e-9, abs=1e-12)
        assert evaluation["steps"] == 3 and evaluation["completed"] is True
        assert set(evaluation["action_spread"]) == {"cpg.mu", "cpg.phi_hk"}
    json.dumps(run.as_dict(), default=float)         # what run_one writes


def test_the_matched_sb3_learners_keep_our_two_learning_rates(cpg_fmu_path, robot_fmu_path):
    """SB3 gives actor and critic one rate and resets it at every update; the matched learners must train with the
    actor's 1e-4 and the critic's 1e-3 (learning/config.py), checked after updates have run."""
    from cosim.system import resolve
    from learning.config import parse_learning
    from learning.env import HexapodEnv

    scenario = TINY_TASK.variant(1, 2)
    config = parse_learning(scenario)
    for learner in ("sb3_ddpg_matched", "sb3_td3_matched"):
        env = HexapodEnv(resolve(scenario), config)
        try:
            model = sb3_model(learner, env, 1, config.ddpg)
            model.learn(total_timesteps=8)
            assert model.actor.optimizer.param_groups[0]["lr"] == config.ddpg.actor_lr == 1e-4
            assert model.critic.optimizer.param_groups[0]["lr"] == config.ddpg.critic_lr == 1e-3
            assert model.batch_size == 3 and list(model.policy.net_arch) == [64, 64]
        finally:
            env.close()


def test_cma_es_greedy_episode_is_the_fixed_action_of_its_mean(tmp_path, cpg_fmu_path, robot_fmu_path):
    """Its greedy evaluation runs the distribution's mean as a fixed action: no spread within the episode, and
    the first one (before any update) is the zero action, the scenario's start (mu 1.75, phi_hk 0)."""
    run = RUNNERS["cma_es"](TINY_TASK, 3, 2, tmp_path)
    first = run.episodes[0]["evaluation"]
    assert first["mean_action"]["cpg.mu"] == pytest.approx(1.75) and first["mean_action"]["cpg.phi_hk"] == 0.0
    assert all(s["sd"] == 0.0 and s["step_change"] == 0.0 for s in first["action_spread"].values())
    spreads = [e["training"]["action_spread"]["cpg.mu"]["sd"] for e in run.episodes]
    assert np.allclose(spreads, 0.0)                 # each candidate is one fixed action for its whole episode
    candidates = [e["training"]["mean_action"]["cpg.mu"] for e in run.episodes]
    assert candidates[0] != candidates[1]            # two candidates of the first generation
