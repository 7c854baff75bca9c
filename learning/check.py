"""The learner checked on its own, so a poor hexapod result cannot be blamed on a broken DDPG: our DDPG on
gymnasium's Pendulum-v1, evaluated deterministically over 10 episodes.

    python -m learning.check [--steps N] [--seed S]

stable-baselines3's tuned DDPG (rl-zoo) reaches a mean return of about -150 on Pendulum; we ask for
-250 or better within 20,000 environment steps.
"""

from __future__ import annotations

import argparse
import functools
import time
from dataclasses import replace

import gymnasium
import numpy as np
import torch

from learning.backends import LocalRollouts
from learning.config import DdpgConfig
from learning.ddpg import Ddpg
from learning.train import Trainer

PENDULUM_STEPS = 20_000
PENDULUM_TARGET_RETURN = -250.0
#: Pendulum settings: the hexapod's defaults but for the learning rates (Pendulum's rewards are about 100x
#: larger per step, the critic needs the smaller step) and an earlier start of the updates.
PENDULUM_CONFIG = replace(DdpgConfig(), actor_lr=1e-3, critic_lr=1e-3, learning_starts=1000, exploration_noise=0.1)


def pendulum() -> gymnasium.Env:
    """Pendulum-v1 with its [-2, 2] N.m torque rescaled to the learner's [-1, 1]."""
    return gymnasium.wrappers.RescaleAction(gymnasium.make("Pendulum-v1"), -1.0, 1.0)


def evaluate(learner: Ddpg, make_env: functools.partial | object, episodes: int, seed: int) -> list[float]:
    """Returns of `episodes` deterministic episodes of the learner's actor."""
    env = make_env()
    returns = []
    try:
        for e in range(episodes):
            obs, _ = env.reset(seed=seed + e)
            total, done = 0.0, False
            while not done:
                action = learner.act(obs[None, :], explore=False)[0]
                obs, reward, terminated, truncated, _ = env.step(action)
                total += float(reward)
                done = terminated or truncated
            returns.append(total)
    finally:
        env.close()
    return returns


def check_pendulum(steps: int = PENDULUM_STEPS, seed: int = 0, config: DdpgConfig = PENDULUM_CONFIG) -> dict:
    """Train for `steps` environment steps (200 per episode), then evaluate 10 episodes."""
    torch.set_num_threads(1)
    started = time.perf_counter()
    rollouts = LocalRollouts([pendulum])
    try:
        trainer = Trainer(rollouts, config, seed, seconds_per_step=0.05)
        trainer.run(steps // 200)
    finally:
        rollouts.close()
    returns = evaluate(trainer.learner, pendulum, 10, seed=10_000 + seed)
    return {"steps": trainer.state.global_step, "mean_return": float(np.mean(returns)), "returns": returns,
            "training_returns": [e["return"] for e in trainer.state.episodes],
            "wall_s": time.perf_counter() - started, "target": PENDULUM_TARGET_RETURN}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m learning.check", description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=PENDULUM_STEPS)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    result = check_pendulum(args.steps, args.seed)
    print(f"Pendulum-v1, {result['steps']} steps: mean return {result['mean_return']:.1f} over 10 episodes "
          f"(target >= {PENDULUM_TARGET_RETURN:g}), {result['wall_s']:.0f} s")
    return 0 if result["mean_return"] >= PENDULUM_TARGET_RETURN else 1


if __name__ == "__main__":
    raise SystemExit(main())
