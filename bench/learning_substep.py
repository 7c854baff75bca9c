"""Does a coarser robot sub-step change what the learner sees? Each learn_* scenario's environment stepped
through the same random action sequences at its terrain's converged default sub-step
(terrain.CONVERGED_SUB_STEP_S, what the scenario runs at unless it sets its own) and at twice it, against half
the default (the reference). A learn_* scenario may train at a coarser sub-step than its default only where
this study says it is good for training (tests/unit/test_learning_substep.py holds the shipped scenarios to it).

The learner sees observations and rewards, and the episode's end. For every scenario and sub-step this reports:

- `reward_error`: RMS of (reward - reference reward) over the steps both runs saw, the terminal reward of a
  safety event left out, over the standard deviation of the reference's rewards (the differences between actions
  that the critic must learn); 0.05 means the sub-step's error is 5 % of that signal;
- `return_error`: the largest |return - reference return| over the sequences that end alike, over the spread
  (max - min) of the reference's returns;
- `return_rank_correlation`: Spearman's correlation of the returns of the sequences that end alike with the
  reference's (1: the same order of better and worse action sequences);
- `observation_error`: per observation component, the RMS error over the steps, over that component's
  standard deviation in the reference; the largest over the components that vary (the vertical and angular
  velocities at the period's end are the first to move);
- `differing_ends`: sequences that end at another step or by another event than the reference's. A safety
  event is a threshold on a peak over the action period (a joint torque, say): a peak near its threshold flips
  with the sub-step, the reference's own included (0.25 ms against 0.5 ms flips some as well).

A sub-step coarser than the scenario's default is good enough for training when reward, return and observation
errors are at most TOLERANCE, the returns keep their order (correlation >= MIN_RANK_CORRELATION, from at least
three sequences that end alike) and it flips no more ends than the default sub-step does against the same
reference (the default's own row is the status quo, reported only). On a scenario where no episode ends by a
safety event the last criterion holds trivially; and random actions are not the near-optimal ones training
ends on: a pass here is necessary, not sufficient. Random actions (uniform
in [-1, 1], a new one each 1 s step) stand for the exploration the learner does; each sequence starts from the
scenario's randomised reset with the same seed at every sub-step.

    python -m bench.learning_substep [--sequences N] [--steps N] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from bench.substep_convergence import with_robot_parameters, without_own_sub_step
from components.robot.reference import RobotConfig
from cosim.scenario import Scenario, load_scenario
from cosim.system import resolve

SCENARIO_DIR = Path(__file__).resolve().parents[1] / "scenarios"
RESULTS = Path(__file__).resolve().parent / "results" / "learning_substep.json"
SEQUENCES = 12
STEPS = 20
TOLERANCE = 0.05
MIN_RANK_CORRELATION = 0.95


@dataclass(frozen=True)
class Episodes:
    """What the learner saw in each sequence: rewards (steps,), observations (steps, n), and how it ended."""

    rewards: list[np.ndarray]
    observations: list[np.ndarray]
    ends: list[str]


@dataclass(frozen=True)
class Comparison:
    """One scenario at one sub-step against the reference sub-step (see the module docstring)."""

    scenario: str
    sub_step_s: float
    reference_sub_step_s: float
    reward_error: float
    return_error: float
    return_rank_correlation: float
    observation_error: float
    differing_ends: int

    def good_for_training(self, default: Comparison) -> bool | None:
        """Within the tolerances, and no more flipped ends than `default` (the default sub-step's comparison);
        None for the default itself."""
        if self.sub_step_s <= default.sub_step_s:
            return None
        return (self.reward_error <= TOLERANCE and self.return_error <= TOLERANCE
                and self.observation_error <= TOLERANCE
                and self.return_rank_correlation >= MIN_RANK_CORRELATION      # NaN (too few alike to rank) fails
                and self.differing_ends <= default.differing_ends)


def shipped_sub_step_s(scenario: Scenario) -> float:
    """The robot's sub-step as the scenario resolves it (its terrain preset's converged default, or its own)."""
    system = resolve(scenario)
    robot = next(c for c in system.components if c.kind == "robot")
    return float(robot.start_values.get("sub_step", RobotConfig().sub_step_s))


def action_sequences(n_actions: int, sequences: int, steps: int) -> list[np.ndarray]:
    """`sequences` arrays (steps, n_actions) of uniform actions in [-1, 1], the same for every sub-step."""
    rng = np.random.default_rng(20261216)
    return [rng.uniform(-1.0, 1.0, (steps, n_actions)) for _ in range(sequences)]


def run_episodes(scenario: Scenario, sub_step_s: float, sequences: list[np.ndarray]) -> Episodes:
    """The env at `sub_step_s` through each action sequence from the reset of seed = its index."""
    from learning.env import HexapodEnv

    env = HexapodEnv(resolve(with_robot_parameters(scenario, sub_step=sub_step_s)))
    rewards, observations, ends = [], [], []
    try:
        for seed, actions in enumerate(sequences):
            observation, _ = env.reset(seed=seed)
            seen, got, end = [observation], [], "truncated"
            for action in actions:
                observation, reward, terminated, _, info = env.step(action)
                seen.append(observation)
                got.append(reward)
                if terminated:
                    end = f"{info['termination']} at step {len(got)}"
                    break
            rewards.append(np.array(got))
            observations.append(np.array(seen))
            ends.append(end)
    finally:
        env.close()
    return Episodes(rewards, observations, ends)


def _spearman(a: np.ndarray, b: np.ndarray) -> float:
    rank_a, rank_b = np.argsort(np.argsort(a)), np.argsort(np.argsort(b))
    if np.all(rank_a == rank_a[0]) or np.all(rank_b == rank_b[0]):
        return 1.0
    return float(np.corrcoef(rank_a, rank_b)[0, 1])


def compare(name: str, sub_step_s: float, reference_s: float, run: Episodes, reference: Episodes) -> Comparison:
    """The errors of `run` against `reference` over the steps both saw (an episode may end earlier in one)."""
    reward_differences, reference_rewards, observation_differences, reference_observations = [], [], [], []
    alike = [ours == theirs for ours, theirs in zip(run.ends, reference.ends, strict=True)]
    for ours, theirs, ours_obs, theirs_obs, ours_end, theirs_end in zip(
            run.rewards, reference.rewards, run.observations, reference.observations, run.ends, reference.ends,
            strict=True):
        n = min(len(ours), len(theirs))
        ends_on_event = (ours_end != "truncated" and len(ours) == n) or (theirs_end != "truncated" and len(theirs) == n)
        shaped = n - 1 if ends_on_event else n
        reward_differences.append(ours[:shaped] - theirs[:shaped])
        reference_rewards.append(theirs[:shaped])
        observation_differences.append(ours_obs[:n + 1] - theirs_obs[:n + 1])
        reference_observations.append(theirs_obs[:n + 1])
    rewards_ref = np.concatenate(reference_rewards)
    reward_error = float(np.sqrt(np.mean(np.concatenate(reward_differences) ** 2)) / max(rewards_ref.std(), 1e-12))
    returns = np.array([r.sum() for r in run.rewards])
    returns_ref = np.array([r.sum() for r in reference.rewards])
    spread = max(float(returns_ref.max() - returns_ref.min()), 1e-12)
    return_error = float(np.abs(returns - returns_ref)[alike].max() / spread) if any(alike) else math.inf
    observations_ref = np.concatenate(reference_observations)
    scale = observations_ref.std(axis=0)
    varying = scale > 1e-9
    rms = np.sqrt(np.mean(np.concatenate(observation_differences) ** 2, axis=0))
    observation_error = float((rms[varying] / scale[varying]).max())
    rank = _spearman(returns[alike], returns_ref[alike]) if sum(alike) >= 3 else math.nan
    return Comparison(name, sub_step_s, reference_s, reward_error, return_error, rank, observation_error,
                      alike.count(False))


def study(scenario_paths: list[Path], sequences: int = SEQUENCES, steps: int = STEPS) -> list[Comparison]:
    """Every scenario at its default sub-step and twice it, against half its default."""
    comparisons = []
    for path in scenario_paths:
        scenario = without_own_sub_step(load_scenario(path))
        default = shipped_sub_step_s(scenario)
        from learning.config import parse_learning

        n_actions = len(parse_learning(scenario).actions)
        actions = action_sequences(n_actions, sequences, steps)
        reference = run_episodes(scenario, default / 2, actions)
        for sub_step in (default, 2 * default):
            comparisons.append(compare(scenario.name, sub_step, default / 2, run_episodes(scenario, sub_step, actions),
                                       reference))
    return comparisons


def learning_scenarios() -> list[Path]:
    return sorted(SCENARIO_DIR.glob("learn_*.toml"))


def study_inputs() -> dict[str, str]:
    """What the study's numbers depend on: the FMUs' sources, each learning scenario's text and this module's
    source (sha256 each; no paths or compiler versions), so a test can tell a study made on other physics or
    other rules."""
    import hashlib

    from components.cpg import fmu as cpg_fmu
    from components.fmi3.build import source_digest
    from components.robot import fmu as robot_fmu

    inputs = {"robot_fmu": source_digest(robot_fmu.spec()), "cpg_fmu": source_digest(cpg_fmu.spec()),
              "bench/learning_substep.py": hashlib.sha256(Path(__file__).read_bytes()).hexdigest()}
    for path in learning_scenarios():
        inputs[path.name] = hashlib.sha256(path.read_bytes()).hexdigest()
    return inputs


def _json_safe(row: dict) -> dict:
    """NaN (a correlation from too few sequences) and infinity (no sequence ends alike) as None: JSON has
    neither; read back as NaN, which fails every criterion."""
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in row.items()}


def comparison_of(row: dict) -> Comparison:
    """A committed row back as a Comparison (None back to NaN)."""
    fields = {k: v for k, v in row.items() if k != "good_for_training"}
    return Comparison(**{k: (math.nan if v is None else v) for k, v in fields.items()})


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.learning_substep", description=__doc__.splitlines()[0])
    parser.add_argument("--sequences", type=int, default=SEQUENCES, help=f"action sequences (default {SEQUENCES})")
    parser.add_argument("--steps", type=int, default=STEPS, help=f"steps of 1 s per sequence (default {STEPS})")
    parser.add_argument("--json", type=Path, help=f"write the comparisons (the committed ones: {RESULTS})")
    args = parser.parse_args(argv)
    comparisons = study(learning_scenarios(), args.sequences, args.steps)
    defaults = {c.scenario: c for c in comparisons if c.sub_step_s == 2 * c.reference_sub_step_s}
    for c in comparisons:
        good = c.good_for_training(defaults[c.scenario])
        verdict = "the default" if good is None else "good for training" if good else "NOT good for training"
        print(f"{c.scenario:32s} {c.sub_step_s * 1e3:5.2f} ms vs {c.reference_sub_step_s * 1e3:5.3f} ms: reward "
              f"{c.reward_error:.4f}, return {c.return_error:.4f}, rank {c.return_rank_correlation:.3f}, observation "
              f"{c.observation_error:.4f}, ends flipped {c.differing_ends} -> {verdict}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        shipped = {path.stem: shipped_sub_step_s(load_scenario(path)) for path in learning_scenarios()}
        rows = [_json_safe({**asdict(c), "good_for_training": c.good_for_training(defaults[c.scenario])})
                for c in comparisons]
        args.json.write_text(json.dumps({"sequences": args.sequences, "steps": args.steps, "tolerance": TOLERANCE,
                                         "min_rank_correlation": MIN_RANK_CORRELATION, "shipped_sub_step_s": shipped,
                                         "inputs": study_inputs(), "comparisons": rows}, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
