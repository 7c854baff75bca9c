"""A trained policy, run deterministically: inside training (one greedy episode every few episodes) and as
`hexapod evaluate CKPT` (one episode through `hexapod run`'s machinery: the normal run log, metrics,
summary).

The policy controller observes and acts exactly as the env does (features.py), at every action
period, starting from the scenario's start values without noise.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

from components.errors import CheckpointError, MasterError, ScenarioError
from cosim.master import Master
from cosim.run import MAX_LOG_BYTES, RunResult, run_scenario
from cosim.scenario import load_scenario, scenario_variant
from cosim.system import System, resolve
from learning.checkpoint import Policy
from learning.config import LearningConfig, ResetConfig, parse_learning
from learning.ddpg import Ddpg
from learning.env import HexapodEnv, mean_action_values
from learning.features import Reading, action_values, observation, observation_size
from learning.period import ActionPeriods, instability_event

#: The settled velocity is the mean over the second half of an evaluation episode: the first half carries the
#: start (the policy's first actions, the body's first strides; without the CPG's limb relock also the limb
#: layer's 52 s time constant), as the sweep's settled velocity leaves out the first half of its runs.
SETTLED_FRACTION = 0.5
#: What a greedy evaluation reports of how the policy walked, beside its velocity (the episode summary's keys).
BEHAVIOUR = ("lateral_drift_cm", "heading_change_deg", "action_spread", "reward_terms")


class GreedyEvaluator:
    """One deterministic episode of the learner's actor on a noise-free copy of the training env."""

    def __init__(self, system: System, config: LearningConfig) -> None:
        self.env = HexapodEnv(system, dataclasses.replace(config, reset=ResetConfig(0.0, 0.0, 0.0)))

    def __call__(self, learner: Ddpg) -> dict[str, Any]:
        obs, _ = self.env.reset(seed=0)
        positions, total, info = [float(self.env.observer.read().position_m[0])], 0.0, {}
        for _ in range(self.env.config.episode_steps):
            obs, reward, terminated, truncated, info = self.env.step(learner.act(obs[None, :], explore=False)[0])
            total += reward
            positions.append(float(self.env.observer.read().position_m[0]))
            if terminated or truncated:
                break
        period = self.env.config.action_period_s
        steps = len(positions) - 1
        half = max(1, int(steps * (1 - SETTLED_FRACTION)))
        settled = (positions[-1] - positions[half]) / ((steps - half) * period) * 100 if steps > half else 0.0
        episode = info.get("episode", {})
        return {"return": total, "steps": steps, "completed": steps == self.env.config.episode_steps
                and not info.get("termination"), "termination": info.get("termination", ""),
                "forward_velocity_cm_per_s": episode.get("forward_velocity_cm_per_s", 0.0),
                "settled_velocity_cm_per_s": settled, "mean_action": episode.get("mean_action", {}),
                **{key: episode[key] for key in BEHAVIOUR if key in episode}}

    def close(self) -> None:
        self.env.close()


class FixedAction:
    """A policy that gives one action whatever it sees: a fixed action scored exactly as a learner's greedy
    episode is (the benchmark's reference search and its CMA-ES baseline)."""

    def __init__(self, config: LearningConfig, values: dict[str, float]) -> None:
        """`values`: input -> value of every action input (e.g. {"cpg.mu": 2.0, "cpg.phi_hk": 1.57})."""
        missing = [spec.input for spec in config.actions if spec.input not in values]
        if missing or len(values) != len(config.actions):
            raise ValueError(f"a fixed action needs a value for exactly {', '.join(s.input for s in config.actions)}")
        self.action = np.array([spec.normalized(values[spec.input]) for spec in config.actions], dtype=np.float32)

    def act(self, obs: np.ndarray, explore: bool = False) -> np.ndarray:
        return np.repeat(self.action[None, :], len(obs), axis=0)


class PolicyController:
    """`run_scenario`'s controller: at every action period's boundary, the env's observation and the actor's
    action, applied through the same `ActionPeriods` as the env; a safety event or a failed step ends the run.
    Its periods are set up at the first call, when the run's master exists."""

    def __init__(self, learner: Ddpg, config: LearningConfig) -> None:
        self.learner, self.config = learner, config
        self.periods: ActionPeriods | None = None
        self.last_action: np.ndarray | None = None
        self.start: Reading | None = None
        self.actions: list[np.ndarray] = []
        self.termination = ""

    def __call__(self, master: Master) -> bool:
        """At each communication point; True stops the run (a Table 7 event)."""
        if self.periods is None:
            self.periods = ActionPeriods(master, self.config)
            self.last_action = self.periods.initial_action()
        if master.step_index % self.periods.steps_per_action:
            return False
        reading, event = self.periods.end()
        if self.start is None:
            self.start = reading
        elif event is not None:
            self.termination = event
            return True
        obs = observation(reading, self.start, self.last_action, self.periods.observer.slope_rad,
                          self.config.realised_phase)
        self.last_action, _ = self.periods.apply(self.learner.act(obs[None, :], explore=False)[0])
        self.actions.append(self.last_action)
        return False

    def step_failed(self, master: Master, error: MasterError) -> bool:
        """The physics left its valid region: the episode ends there, as in the env (run_scenario logs it)."""
        self.termination = instability_event(error)
        return True

    def mean_action(self) -> dict[str, float]:
        if self.actions:
            return mean_action_values(self.config, self.actions)
        return action_values(self.config, self.last_action) if self.last_action is not None else {}


def evaluate_checkpoint(checkpoint_path: Path, scenario_path: Path | None = None, log_path: Path | None = None,
                        log: bool = True, progress: Any = None,  # noqa: ANN401
                        max_log_bytes: float | None = MAX_LOG_BYTES) -> tuple[System, RunResult, dict[str, float], str]:
    """One deterministic episode of a checkpoint's policy (a policy file, or a full checkpoint), on its training
    scenario or on `scenario_path`; the run's system and result, the mean action, and the termination ("" if it
    ran its whole length)."""
    checkpoint = Policy.load(checkpoint_path)
    trained_scenario = checkpoint.scenario()
    scenario = load_scenario(scenario_path) if scenario_path is not None else trained_scenario
    if log and not scenario.logging.enabled:      # a learning scenario logs no runs; its evaluation does
        scenario = scenario_variant(scenario, {"logging.enabled": True})
    system = resolve(scenario)
    config = parse_learning(scenario)
    trained = parse_learning(trained_scenario)
    if trained.actions != config.actions or trained.realised_phase != config.realised_phase:
        raise ScenarioError(str(scenario.path), "learning.actions",
                            "its actions or observation differ from those the policy was trained with "
                            f"({', '.join(f'{a.input} [{a.low:g}, {a.high:g}]' for a in trained.actions)})")
    expected = observation_size(len(config.actions), config.realised_phase)
    if checkpoint.n_observations != expected:
        raise CheckpointError(str(checkpoint_path), f"its actor takes {checkpoint.n_observations} observations; the "
                                                    f"scenario gives {expected} (a policy for another observation)")
    policy = PolicyController(checkpoint.actor(len(config.actions), trained.ddpg), config)
    stop = config.episode_steps * config.action_period_s + system.scenario.experiment.start_s
    result = run_scenario(system, stop, log_path, log, progress=progress, controller=policy,
                          max_log_bytes=max_log_bytes)
    return system, result, policy.mean_action(), policy.termination
