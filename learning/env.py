"""The hexapod as a gymnasium environment, over the master's public API (never an FMU handle).

One step applies an action (the CPG inputs of `[learning] actions`, scaled from [-1, 1]) and runs the
co-simulation for one action period (default 1 s, the paper's sampling time). The episode ends on a
Table 7 safety event (terminated, with the terminal reward) or after `episode_steps` (truncated).
Observation, reward and events: `features.py`.

Reset: with no noise configured, the saved start state is restored (about 10 us). Otherwise the
master re-initializes (about 0.1 ms) with randomised start values drawn from the env's generator
(seeded by `reset(seed=...)`, in the trainer from the scenario's seed): every oscillator's phase off
the gait's pattern, the start height and heading of the base. The same seed gives the same episode.
"""

from __future__ import annotations

import copy
import math
import multiprocessing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np

from components.cpg.equations import CpgParameters, numeric_pattern
from components.cpg.gaits import GAITS
from components.errors import ScenarioError
from cosim.interrupts import leave_signals_to_parent
from cosim.master import Master, SystemState
from cosim.system import System, load_system
from learning.config import LearningConfig, parse_learning
from learning.features import (
    OBSERVATION_LIMIT,
    REWARD_TERMS,
    Reading,
    observation,
    observation_size,
    reward_terms,
    wrapped,
)
from learning.period import ActionPeriods, instance_of_kind


def _action_columns(config: LearningConfig, actions: list[np.ndarray]) -> np.ndarray:
    """The input values of policy actions, (n_steps, n_actions)."""
    return np.array([[spec.value(float(a)) for spec, a in zip(config.actions, action, strict=True)]
                     for action in actions])


def mean_action_values(config: LearningConfig, actions: list[np.ndarray]) -> dict[str, float]:
    """The mean input values of policy actions (each (n_actions,) in [-1, 1]); a phase (a whole-circle range) as
    the circular mean, so actions near +-pi average to pi and not to 0."""
    if not actions:
        return {}
    values = _action_columns(config, actions)
    mean = {}
    for k, spec in enumerate(config.actions):
        column = values[:, k]
        mean[spec.input] = (math.atan2(float(np.sin(column).mean()), float(np.cos(column).mean()))
                            if spec.circular else float(column.mean()))
    return mean


def action_spread_values(config: LearningConfig, actions: list[np.ndarray]) -> dict[str, dict[str, float]]:
    """How the actions of an episode moved, per input: `sd`, the standard deviation about the mean (for a phase
    the circular one, sqrt(-2 ln R)), and `step_change`, the mean |change| from one action to the next (a phase's
    change taken the short way round). A policy that alternates between two values every step has a large
    step_change beside a mean that looks calm."""
    if not actions:
        return {}
    values = _action_columns(config, actions)
    spread = {}
    for k, spec in enumerate(config.actions):
        column = values[:, k]
        if spec.circular:
            resultant = math.hypot(float(np.cos(column).mean()), float(np.sin(column).mean()))
            sd = math.sqrt(max(-2.0 * math.log(min(max(resultant, 1e-300), 1.0)), 0.0))
            changes = np.abs(np.angle(np.exp(1j * np.diff(column))))
        else:
            sd, changes = float(column.std()), np.abs(np.diff(column))
        spread[spec.input] = {"sd": sd, "step_change": float(changes.mean()) if changes.size else 0.0}
    return spread


@dataclass
class EpisodeTotals:
    """What the trainer reports of an episode: return and each reward term's sum, length, actions, energy."""

    config: LearningConfig
    steps: int = 0
    abs_work_j: float = 0.0
    actions: list[np.ndarray] = field(default_factory=list)
    terms: dict[str, float] = field(default_factory=lambda: dict.fromkeys(REWARD_TERMS, 0.0))

    def add(self, terms: dict[str, float], action: np.ndarray, abs_work_j: float) -> None:
        """One step: its reward terms (RewardTerms' fields, weighted and signed), the action, the work."""
        for name in REWARD_TERMS:
            self.terms[name] += float(terms[name])
        self.steps += 1
        self.abs_work_j += abs_work_j
        self.actions.append(np.asarray(action, dtype=float))

    @property
    def reward(self) -> float:
        """The episode's return: its terms' sums added up."""
        return float(sum(self.terms.values()))

    def mean_action(self) -> dict[str, float]:
        return mean_action_values(self.config, self.actions)

    def summary(self, start: Reading, end: Reading, termination: str) -> dict[str, Any]:
        duration = end.time_s - start.time_s
        return {"return": self.reward, "steps": self.steps, "termination": termination,
                "forward_velocity_cm_per_s": float(end.position_m[0] - start.position_m[0]) / duration * 100
                if duration > 0 else 0.0,
                "lateral_drift_cm": float(end.position_m[1] - start.position_m[1]) * 100,
                "heading_change_deg": math.degrees(wrapped(float(end.rpy_rad[2] - start.rpy_rad[2]))),
                "abs_work_j": self.abs_work_j,
                "reward_terms": dict(self.terms),
                "mean_action": self.mean_action(),
                "action_spread": action_spread_values(self.config, self.actions)}


class HexapodEnv(gymnasium.Env):
    """gymnasium.Env of a learning scenario; `close()` frees the FMUs."""

    metadata = {"render_modes": []}

    def __init__(self, scenario: str | Path | System, config: LearningConfig | None = None,
                 ignore_interrupts: bool = False, worker: int = 0) -> None:
        """`ignore_interrupts`: a rollout worker process leaves Ctrl-C and SIGTERM to the trainer (which stops
        it after saving a checkpoint); `worker`: its index."""
        self.worker = worker
        if ignore_interrupts and multiprocessing.parent_process() is not None:
            # a rollout worker process (not the trainer's own process, where gymnasium builds one env to read
            # the spaces): Ctrl-C and SIGTERM are the trainer's, which stops its workers itself
            leave_signals_to_parent(ignore_sigterm=True)
        self.system = scenario if isinstance(scenario, System) else load_system(scenario)
        self.config = config or parse_learning(self.system.scenario)
        self.robot = instance_of_kind(self.system, "robot")
        self.cpg = instance_of_kind(self.system, "cpg")
        self.master = Master(self.system)
        try:
            self._check_actions()
            self.periods = ActionPeriods(self.master, self.config)
            self.observer = self.periods.observer
            self._start_state = self.master.save_state()
        except BaseException:
            self.master.close()
            raise
        n = len(self.config.actions)
        self.action_space = gymnasium.spaces.Box(-1.0, 1.0, (n,), np.float32)
        self.observation_space = gymnasium.spaces.Box(-OBSERVATION_LIMIT, OBSERVATION_LIMIT,
                                                      (observation_size(n, self.config.realised_phase),), np.float32)
        self._initial_action = self.periods.initial_action()
        self._episode_step = 0
        self._last_action = self._initial_action.copy()
        self._start: Reading | None = None
        self._before: Reading | None = None
        self._episode = EpisodeTotals(self.config)

    def _check_actions(self) -> None:
        for i, spec in enumerate(self.config.actions):
            resolved = self.system.component(spec.component)
            ref = resolved.variables.get(spec.variable)
            if ref is None or ref.causality != "input" or ref.type != "Float64":
                raise ScenarioError(str(self.system.scenario.path), f"learning.actions[{i}]",
                                    f"{spec.input} is not a Float64 input")
            if (ref.min is not None and spec.low < ref.min) or (ref.max is not None and spec.high > ref.max):
                raise ScenarioError(str(self.system.scenario.path), f"learning.actions[{i}]",
                                    f"[{spec.low}, {spec.high}] leaves {spec.input}'s range [{ref.min}, {ref.max}]")

    # ------------------------------------------------------------------ gymnasium API

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        noise = self.config.reset
        if noise.phase_noise_deg == 0 and noise.base_height_noise_m == 0 and noise.base_yaw_noise_deg == 0:
            self.master.restore_state(self._start_state)
        else:
            self.master.reset(self._random_start_values())
        self._episode_step = 0
        self._last_action = self._initial_action.copy()
        self.periods.new_window()
        self._start = self._before = self.observer.read()
        self._episode = EpisodeTotals(self.config)
        return self._observation(self._start), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        action, values = self.periods.apply(action)
        self._last_action = action
        after, event = self.periods.end(self.periods.run())
        terminated = event is not None
        terms = reward_terms(self._before, after, self._start, self.observer.slope_rad, self.config.reward,
                             terminated)
        period = after.time_s - self._before.time_s
        info = {"forward_velocity_m_per_s": float(after.position_m[0] - self._before.position_m[0]) / period
                if period > 0 else 0.0,
                "abs_work_j": after.total_abs_work_j - self._before.total_abs_work_j,
                "termination": event or "", "time_s": after.time_s, "reward_terms": terms.__dict__,
                "action_values": values}
        self._before = after
        self._episode_step += 1
        truncated = not terminated and self._episode_step >= self.config.episode_steps
        self._episode.add(terms.__dict__, action, info["abs_work_j"])
        if terminated or truncated:
            info["episode"] = self._episode.summary(self._start, after, event or "")
        return self._observation(after), float(terms.total), terminated, truncated, info

    def close(self) -> None:
        self.master.close()

    # ------------------------------------------------------------------ internals

    def _observation(self, reading: Reading) -> np.ndarray:
        return observation(reading, self._start or reading, self._last_action, self.observer.slope_rad,
                           self.config.realised_phase)

    def _random_start_values(self) -> dict[str, dict[str, object]]:
        """CPG phases off the gait's pattern, base start height and yaw: drawn from self.np_random."""
        noise, rng = self.config.reset, self.np_random
        cpg = self.system.component(self.cpg).start_values
        defaults = CpgParameters()
        params = CpgParameters(gait=GAITS[int(cpg.get("gait", 0))].name, mu=float(cpg.get("mu", defaults.mu)),
                               mu_body=float(cpg.get("mu_body", defaults.mu_body)),
                               phi_hk_rad=float(cpg.get("phi_hk", defaults.phi_hk_rad)))
        z = numeric_pattern(params)[:36]
        radius, phase = np.hypot(z[0::2], z[1::2]), np.arctan2(z[1::2], z[0::2])
        phase = phase + np.radians(noise.phase_noise_deg) * rng.standard_normal(phase.size)
        state = np.empty(36)
        state[0::2], state[1::2] = radius * np.cos(phase), radius * np.sin(phase)
        robot = self.system.component(self.robot).start_values
        position = np.asarray(robot.get("base_position_start", self.master.get(self.robot, "base_position_start")),
                              float)
        rpy = np.asarray(robot.get("base_rpy_start", self.master.get(self.robot, "base_rpy_start")), float).copy()
        slope = self.observer.slope_rad
        normal = np.array([-math.sin(slope), 0.0, math.cos(slope)])
        position = position + normal * rng.uniform(-1.0, 1.0) * noise.base_height_noise_m
        rpy[2] += math.radians(noise.base_yaw_noise_deg) * rng.uniform(-1.0, 1.0)
        return {self.cpg: {"start_on_pattern": False, "state_start": state.tolist()},
                self.robot: {"base_position_start": position.tolist(), "base_rpy_start": rpy.tolist()}}

    # ------------------------------------------------------------------ checkpoints

    def get_state(self) -> dict[str, Any]:
        """Everything needed to continue exactly from here (master state, generator, episode progress)."""
        state = self.master.save_state()
        return {"step_index": state.step_index, "fmu_states": state.fmu_states,
                "rng": self.np_random.bit_generator.state, "episode_step": self._episode_step,
                "window": self.periods.window, "last_action": self._last_action.copy(), "start": self._start,
                "before": self._before, "episode": copy.deepcopy(self._episode)}

    def set_own_state(self, states: list[dict[str, Any]]) -> None:
        """`set_state` with this worker's entry of every worker's states (a vector env's call)."""
        self.set_state(states[self.worker])

    def set_state(self, state: dict[str, Any]) -> None:
        self.master.restore_state(SystemState(state["step_index"], state["fmu_states"]))
        self.np_random.bit_generator.state = state["rng"]
        self._episode_step, self.periods.window = state["episode_step"], state["window"]
        self._last_action, self._start, self._before = state["last_action"], state["start"], state["before"]
        self._episode = copy.deepcopy(state["episode"])
