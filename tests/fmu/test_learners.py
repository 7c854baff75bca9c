"""The learning benchmark's adapters on the hexapod (learning-rigor issue, item 6): every learner runs its budget of
steps with a greedy episode after each block, on a task shrunk to a few steps, however its episodes end; the
matched stable-baselines3 learners train with our two learning rates; CMA-ES's greedy episode is its mean's fixed
action; the result file holds what the summary reads."""

from __future__ import annotations

import json

import pytest

from bench.learners import ABLATIONS, LEARNERS, RUNNERS, sb3_model
from bench.learning_tasks import Task

TINY = {"learning.episode_steps": 3, "learning.ddpg.learning_starts": 3, "learning.ddpg.batch_size": 3,
        "learning.checkpoint_every": 100, "learning.action_period": 0.2}
TINY_TASK = Task("tiny_flat", "learn_tripod_flat", 3.14, changes=TINY)


@pytest.mark.parametrize("learner", (*LEARNERS, *ABLATIONS))
def test_every_learner_runs_its_budget_of_steps_with_a_greedy_episode_after_each_block(learner, cpg_fmu_path,
                                                                                         robot_fmu_path):
    run = RUNNERS[learner](TINY_TASK, 2, 2)
    assert [b["block"] for b in run.blocks] == [1, 2] and run.block_steps == 3 and run.learner == learner
    for block in run.blocks:
        training, evaluation = block["training"], block["evaluation"]
        assert training["episode_steps"] == [3] and training["endings"] == {"completed": 1}
        assert set(training["reward_terms"]) >= {"progress", "torque", "orientation"}
        assert sum(training["reward_terms"].values()) == pytest.approx(training["returns"][0], rel=1e-9, abs=1e-12)
        assert evaluation["steps"] == 3 and evaluation["completed"] is True
        assert set(evaluation["action_spread"]) == {"cpg.mu", "cpg.phi_hk"}
    json.dumps(run.as_dict(), default=float)         # what run_one writes


@pytest.mark.parametrize("learner", ["ours", "sb3_ddpg_matched", "cma_es"])
def test_the_budget_is_steps_however_the_episodes_end(learner, cpg_fmu_path, robot_fmu_path):
    """With a torque limit every step exceeds, each training episode ends on its first step: a block of 3 steps
    holds 3 of them, each counted with its ending (an episode budget would have given 2 steps of experience)."""
    short = Task("tiny_flat_torque", "learn_tripod_flat", 3.14,
                 changes={**TINY, "learning.safety.max_joint_torque_nm": 1e-6})
    run = RUNNERS[learner](short, 2, 2)
    assert [b["training"]["endings"] for b in run.blocks] == [{"joint torque": 3}] * 2
    assert [b["training"]["episode_steps"] for b in run.blocks] == [[1, 1, 1]] * 2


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


def test_cma_es_greedy_episode_is_the_fixed_action_of_its_mean(cpg_fmu_path, robot_fmu_path):
    """Its greedy evaluation runs the distribution's mean as a fixed action: no spread within the episode, and
    the first one (before any update) is the zero action, the scenario's start (mu 1.75, phi_hk 0)."""
    run = RUNNERS["cma_es"](TINY_TASK, 3, 2)
    first = run.blocks[0]["evaluation"]
    assert first["mean_action"]["cpg.mu"] == pytest.approx(1.75) and first["mean_action"]["cpg.phi_hk"] == 0.0
    assert all(s["sd"] == 0.0 and s["step_change"] == 0.0 for s in first["action_spread"].values())
    candidates = [b["training"]["mean_actions"][0]["cpg.mu"] for b in run.blocks]
    assert candidates[0] != candidates[1]            # two candidates of the first generation
