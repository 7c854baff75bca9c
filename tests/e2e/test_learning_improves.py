"""Learning on the hexapod, not only running (learning-rigor issue, item 6): a short training of our DDPG and of
stable-baselines3's matched DDPG must lift the greedy velocity above what any untrained policy reaches.

The task: flat ground from the learning scenarios' start (mu 1.75, phi_hk 0: the legs barely carry the body
forward), 15 episodes of 40 one-second steps, 100 of them random. The margin, measured on this machine
(2026-12-17): the greedy episodes of untrained policies (seeds 1-10) walked -2.91 to 4.30 cm/s (the random
actor's near-constant action lands anywhere on the phase circle); our trained policies (seeds 1-3) walked 8.62,
8.72 and 8.78, stable-baselines3's matched DDPG 8.71, 8.78 and 8.79 (its untrained actor is ours: the same torch
seed and layers give the same weights). The bar, 6.0 cm/s, is 1.7 cm/s above the best untrained seed and 2.6
below the worst trained one; the untrained policy of the same seed is checked to stay under it in the test itself.
"""

from __future__ import annotations

import pytest

from cosim.scenario import load_scenario, scenario_variant
from tests.helpers import LEARN_FLAT

BAR_CM_PER_S = 6.0
SHORT = {"learning.episode_steps": 40, "learning.ddpg.learning_starts": 100, "learning.evaluate_every": 0,
         "learning.checkpoint_every": 1000}
EPISODES = 15


def _scenario(seed: int):  # noqa: ANN202
    return scenario_variant(load_scenario(LEARN_FLAT), {**SHORT, "seed": seed})


@pytest.fixture(scope="module")
def evaluator(cpg_fmu_path, robot_fmu_path):
    from cosim.system import resolve
    from learning.config import parse_learning
    from learning.evaluate import GreedyEvaluator

    scenario = _scenario(1)
    greedy = GreedyEvaluator(resolve(scenario), parse_learning(scenario))
    yield greedy
    greedy.close()


@pytest.mark.slow
def test_a_short_training_of_our_ddpg_walks_past_every_untrained_policy(evaluator, tmp_path):
    from learning.config import parse_learning
    from learning.ddpg import Ddpg
    from learning.features import observation_size
    from learning.train import train

    seed = 1
    config = parse_learning(_scenario(seed))
    untrained = evaluator(Ddpg(observation_size(2, True), 2, config.ddpg, seed))["settled_velocity_cm_per_s"]
    assert untrained < BAR_CM_PER_S, f"the untrained policy of seed {seed} already walks {untrained:.2f} cm/s"
    result = train(_scenario(seed), episodes=EPISODES, workers=1, out_dir=tmp_path / "train")
    trained = evaluator(result.learner)["settled_velocity_cm_per_s"]
    assert trained >= BAR_CM_PER_S, f"after {EPISODES} episodes the greedy policy walks {trained:.2f} cm/s"


@pytest.mark.slow
def test_stable_baselines3s_matched_ddpg_learns_on_our_env(evaluator):
    """The same budget for SB3's DDPG with our settings (bench/learners.py): its greedy policy must cross the same
    bar, so the env is one SB3 learns on, not only one it runs on."""
    from bench.learners import sb3_model
    from cosim.system import resolve
    from learning.config import parse_learning
    from learning.env import HexapodEnv

    seed = 1
    scenario = _scenario(seed)
    config = parse_learning(scenario)
    env = HexapodEnv(resolve(scenario), config)
    try:
        model = sb3_model("sb3_ddpg_matched", env, seed, config.ddpg)

        class Greedy:
            def act(self, obs, explore=False):  # noqa: ANN001, ANN202
                return model.predict(obs, deterministic=True)[0]

        untrained = evaluator(Greedy())["settled_velocity_cm_per_s"]
        assert untrained < BAR_CM_PER_S, f"SB3's untrained policy already walks {untrained:.2f} cm/s"
        from stable_baselines3.common.callbacks import BaseCallback

        class Episodes(BaseCallback):                 # the same budget as ours: EPISODES episodes, however long
            done = 0

            def _on_step(self) -> bool:
                self.done += int(self.locals["dones"][0])
                return self.done < EPISODES

        model.learn(total_timesteps=10**9, callback=Episodes())
        trained = evaluator(Greedy())["settled_velocity_cm_per_s"]
    finally:
        env.close()
    assert trained >= BAR_CM_PER_S, f"after {EPISODES} episodes SB3's greedy policy walks {trained:.2f} cm/s"
