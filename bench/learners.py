"""The learners of the learning benchmark (learning-rigor issue, item 2), each run the same way: a budget of
training episodes on the task's env (reset noise from the seed), a greedy episode of its current policy after each
one (the noise-free evaluator of `learning/evaluate.py`), the same scoring.

- `ours`: our DDPG (`learning/ddpg.py` through `learning.train`), the scenario's [learning.ddpg] settings;
- `sb3_ddpg_matched`: stable-baselines3's DDPG with our settings (64-64 networks, actor 1e-4 and critic 1e-3,
  batch 128, 200 random steps, one update per step, Gaussian noise 0.2);
- `sb3_ddpg_default`: stable-baselines3's DDPG as its documentation shows it (its defaults, Gaussian noise 0.1);
- `sb3_td3_matched`: stable-baselines3's TD3 (what a user tries after DDPG), the matched DDPG's settings;
- `sb3_sac`: stable-baselines3's SAC, its defaults (3e-4, entropy tuning) but our networks, batch, random steps;
- `cma_es`: no learning: CMA-ES (`cma`) over fixed actions, each candidate one training episode paid its return;
  the greedy episode runs the distribution's mean (`xfavorite`, in the action box).

Each returns a `Run`: per episode the training episode's record (return, reward terms, termination, action
spread) and the greedy evaluation after it.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from bench.learning_tasks import Task

LEARNERS = ("ours", "sb3_ddpg_matched", "sb3_ddpg_default", "sb3_td3_matched", "sb3_sac", "cma_es")
#: The training record's keys kept in a result file (the rest is in the training log where there is one).
TRAINING_KEYS = ("return", "step_rewards", "steps", "termination", "forward_velocity_cm_per_s", "lateral_drift_cm",
                 "heading_change_deg", "reward_terms", "mean_action", "action_spread")


@dataclass
class Run:
    """One learner on one task with one seed."""

    learner: str
    task: str
    seed: int
    episodes: list[dict] = field(default_factory=list)    #: {"episode", "training": {...}, "evaluation": {...}}
    wall_s: float = 0.0

    def as_dict(self) -> dict[str, Any]:
        return {"learner": self.learner, "task": self.task, "seed": self.seed, "wall_s": self.wall_s,
                "episodes": self.episodes}


def _record(episode: int, training: dict, evaluation: dict) -> dict:
    return {"episode": episode, "training": {k: training[k] for k in TRAINING_KEYS if k in training},
            "evaluation": evaluation}


# ----------------------------------------------------------------------------- ours

def run_ours(t: Task, seed: int, episodes: int, out_dir: Path) -> Run:
    from learning.train import train

    scenario = t.variant(seed, episodes)
    started = time.perf_counter()
    result = train(scenario, episodes=episodes, workers=1, out_dir=out_dir, force=True)
    run = Run("ours", t.name, seed, wall_s=time.perf_counter() - started)
    run.episodes = [_record(r["episode"], r, r["evaluation"]) for r in result.episodes]
    return run


# ----------------------------------------------------------------------------- stable-baselines3

def _keep_our_episode(env: Any) -> Any:  # noqa: ANN401 - a gymnasium wrapper made here
    """The env with our episode summary copied to info["hexapod_episode"] (SB3's Monitor overwrites "episode")."""
    import gymnasium

    class KeepEpisode(gymnasium.Wrapper):
        rewards = 0.0

        def reset(self, **kwargs: Any) -> tuple:  # noqa: ANN401
            self.rewards = 0.0
            return self.env.reset(**kwargs)

        def step(self, action: np.ndarray) -> tuple:
            obs, reward, terminated, truncated, info = self.env.step(action)
            self.rewards += float(reward)
            if "episode" in info:        # with the rewards SB3 was given, summed here (a check on the record's)
                info = {**info, "hexapod_episode": {**info["episode"], "step_rewards": self.rewards}}
            return obs, reward, terminated, truncated, info

    return KeepEpisode(env)


def _with_rates(algorithm: type, actor_lr: float, critic_lr: float) -> type:
    """An SB3 off-policy algorithm whose actor and critic take their own learning rates (SB3 gives both one)."""

    class TwoRates(algorithm):  # type: ignore[misc, valid-type]
        def _update_learning_rate(self, optimizers: list) -> None:
            super()._update_learning_rate(optimizers)
            for optimizer, rate in zip(optimizers, (actor_lr, critic_lr), strict=False):
                for group in optimizer.param_groups:
                    group["lr"] = rate

    TwoRates.__name__ = f"{algorithm.__name__}TwoRates"
    return TwoRates


def sb3_model(learner: str, env: Any, seed: int, ddpg: Any) -> Any:  # noqa: ANN401 - SB3's types
    """The SB3 model of `learner` on `env`; `ddpg` our DdpgConfig (the matched settings)."""
    from stable_baselines3 import DDPG, SAC, TD3
    from stable_baselines3.common.noise import NormalActionNoise

    n = env.action_space.shape[0]

    def noise(sd: float) -> NormalActionNoise:
        return NormalActionNoise(np.zeros(n), sd * np.ones(n))

    matched = {"buffer_size": ddpg.buffer_size, "learning_starts": ddpg.learning_starts,
               "batch_size": ddpg.batch_size, "tau": ddpg.tau, "gamma": ddpg.gamma, "train_freq": 1,
               "gradient_steps": ddpg.updates_per_step, "policy_kwargs": {"net_arch": list(ddpg.hidden)}}
    if learner == "sb3_ddpg_default":
        return DDPG("MlpPolicy", env, seed=seed, verbose=0, action_noise=noise(0.1))
    if learner == "sb3_ddpg_matched":
        return _with_rates(DDPG, ddpg.actor_lr, ddpg.critic_lr)(
            "MlpPolicy", env, seed=seed, verbose=0, action_noise=noise(ddpg.exploration_noise),
            learning_rate=ddpg.critic_lr, **matched)
    if learner == "sb3_td3_matched":
        return _with_rates(TD3, ddpg.actor_lr, ddpg.critic_lr)(
            "MlpPolicy", env, seed=seed, verbose=0, action_noise=noise(ddpg.exploration_noise),
            learning_rate=ddpg.critic_lr, **matched)
    if learner == "sb3_sac":
        return SAC("MlpPolicy", env, seed=seed, verbose=0, buffer_size=ddpg.buffer_size,
                   learning_starts=ddpg.learning_starts, batch_size=ddpg.batch_size,
                   policy_kwargs={"net_arch": list(ddpg.hidden)})
    raise ValueError(f"no stable-baselines3 learner {learner!r}")


def run_sb3(learner: str, t: Task, seed: int, episodes: int) -> Run:
    import torch
    from stable_baselines3.common.callbacks import BaseCallback

    from cosim.system import resolve
    from learning.config import parse_learning
    from learning.env import HexapodEnv
    from learning.evaluate import GreedyEvaluator

    torch.set_num_threads(1)
    scenario = t.variant(seed, episodes)
    config = parse_learning(scenario)
    env = _keep_our_episode(HexapodEnv(resolve(scenario), config))
    evaluator = GreedyEvaluator(resolve(scenario), config)
    model = sb3_model(learner, env, seed, config.ddpg)
    run = Run(learner, t.name, seed)

    class Greedy:
        def act(self, obs: np.ndarray, explore: bool = False) -> np.ndarray:
            return model.predict(obs, deterministic=True)[0]

    class EveryEpisode(BaseCallback):
        def _on_step(self) -> bool:
            if self.locals["dones"][0]:
                training = self.locals["infos"][0]["hexapod_episode"]
                run.episodes.append(_record(len(run.episodes) + 1, training, evaluator(Greedy())))
            return len(run.episodes) < episodes

    started = time.perf_counter()
    try:
        # the callback ends the run at the episode budget (episodes ended early by a safety event are shorter)
        model.learn(total_timesteps=10**9, callback=EveryEpisode())
    finally:
        env.close()
        evaluator.close()
    run.wall_s = time.perf_counter() - started
    return run


# ----------------------------------------------------------------------------- CMA-ES over fixed actions

def run_cma_es(t: Task, seed: int, episodes: int, sigma: float = 0.3) -> Run:
    """CMA-ES over the normalised action box from the zero action (the learners' start), sigma 0.3, its default
    population; each candidate is one training episode (the noisy env, the seed's resets) paid its return, as
    the learners are paid; after each, the greedy episode of the current mean (evaluated once per mean: the
    greedy episode is deterministic)."""
    import cma

    from cosim.system import resolve
    from learning.config import parse_learning
    from learning.env import HexapodEnv
    from learning.evaluate import FixedAction, GreedyEvaluator
    from learning.features import action_values

    scenario = t.variant(seed, episodes)
    config = parse_learning(scenario)
    env = HexapodEnv(resolve(scenario), config)
    evaluator = GreedyEvaluator(resolve(scenario), config)
    n = len(config.actions)
    strategy = cma.CMAEvolutionStrategy(np.zeros(n), sigma, {"bounds": [-1, 1], "seed": seed, "verbose": -9})
    run = Run("cma_es", t.name, seed)
    greedy: dict[tuple, dict] = {}
    started = time.perf_counter()
    env.reset(seed=seed)
    try:
        while len(run.episodes) < episodes:
            candidates = strategy.ask()
            returns = []
            for x in candidates[: episodes - len(run.episodes)]:
                training = _episode(env, np.asarray(x, dtype=np.float32))
                returns.append(training["return"])
                favourite = np.asarray(strategy.result.xfavorite)      # the mean in the action box (cma's bounds
                key = tuple(np.round(favourite, 12))                   # map its internal mean onto the box)
                if key not in greedy:
                    greedy[key] = evaluator(FixedAction(config, action_values(config, favourite)))
                run.episodes.append(_record(len(run.episodes) + 1, training, greedy[key]))
            if len(returns) == len(candidates):
                strategy.tell(candidates, [-r for r in returns])
    finally:
        env.close()
        evaluator.close()
    run.wall_s = time.perf_counter() - started
    return run


def _episode(env: Any, action: np.ndarray) -> dict:  # noqa: ANN401 - a HexapodEnv
    """One training episode of a fixed action (the env resets itself first); its summary, with the sum of the
    rewards the env returned."""
    env.reset()
    rewards = 0.0
    while True:
        _, reward, terminated, truncated, info = env.step(action)
        rewards += float(reward)
        if terminated or truncated:
            return {**info["episode"], "step_rewards": rewards}


RUNNERS: dict[str, Callable[..., Run]] = {
    "ours": lambda t, seed, episodes, out_dir: run_ours(t, seed, episodes, out_dir),
    **{name: (lambda t, seed, episodes, out_dir, name=name: run_sb3(name, t, seed, episodes))
       for name in ("sb3_ddpg_matched", "sb3_ddpg_default", "sb3_td3_matched", "sb3_sac")},
    "cma_es": lambda t, seed, episodes, out_dir: run_cma_es(t, seed, episodes),
}
