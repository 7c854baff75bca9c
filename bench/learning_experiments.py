"""The paper's learning experiments side by side (learning issue, section 4): for every learn_* scenario at both
readings of the CPG frequency (omega = 3.14 and 6.28 rad/s), a sweep of the two actions (the reference: its best
settled velocity), a short DDPG training with a greedy evaluation after every episode, the episodes it takes to
reach 95 % of the sweep's best, and the learned action on the sweep surface; stable-baselines3's DDPG on the same
env; the extended action space (hip amplitude and frequency too, with the leg-overlap safety event).

    python -m bench.learning_experiments [--episodes N] [--sweep-stop S] [--only NAME ...] [--out DIR]
                                         [--reuse-sweeps]

Writes DIR/results.json and, per experiment, DIR/NAME/ (training log, checkpoints, learning_curve.png,
sweep_velocity.png, sweep_energy.png). Takes about an hour on 2 cores with the defaults.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from collections import Counter
from pathlib import Path

from cosim.scenario import Scenario, load_scenario, scenario_variant
from learning.sweep import grid_axes, plot_sweep, sweep

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ("learn_tripod_flat", "learn_tripod_sand_paper", "learn_tripod_soft_sand", "learn_quadruped_up_slope")
OMEGAS = (3.14, 6.28)
EPISODES = 30
SWEEP_STOP_S = 200.0
EXTENDED_ACTIONS = [
    {"input": "cpg.mu", "low": 0.5, "high": 3.0},
    {"input": "cpg.phi_hk", "low": -3.141592653589793, "high": 3.141592653589793},
    {"input": "cpg.mu_body", "low": 0.5, "high": 1.5},
    {"input": "cpg.omega", "low": 3.14, "high": 6.28},
]


def variant(name: str, omega: float, evaluate_every: int = 1, extended: bool = False,
            changes: dict[str, object] | None = None, suffix: str = "") -> Scenario:
    """The shipped scenario `name` at `omega`, a greedy evaluation every episode, `changes` applied, named
    <name>_omega<omega>[_extended]<suffix>."""
    label = f"{name}_omega{omega:g}" + ("_extended" if extended else "") + suffix
    edits: dict[str, object] = {"components.cpg.inputs.omega": omega, "learning.evaluate_every": evaluate_every,
                                **({"learning.actions": EXTENDED_ACTIONS} if extended else {}), **(changes or {})}
    return scenario_variant(load_scenario(ROOT / "scenarios" / f"{name}.toml"), edits, name=label)


def episodes_to(records: list[dict], threshold_cm_per_s: float) -> int | None:
    """The first episode whose greedy evaluation's settled velocity reaches the threshold."""
    for record in records:
        evaluation = record.get("evaluation")
        if evaluation and evaluation["settled_velocity_cm_per_s"] >= threshold_cm_per_s:
            return int(record["episode"])
    return None


def best_evaluation(records: list[dict]) -> dict:
    evaluated = [r["evaluation"] for r in records if "evaluation" in r]
    return max(evaluated, key=lambda e: e["settled_velocity_cm_per_s"]) if evaluated else {}


def run_sweep(scenario: Scenario, out: Path, stop_s: float) -> dict:
    from cosim.system import resolve

    axes = grid_axes(resolve(scenario))
    started = time.perf_counter()
    result = sweep(scenario, axes, stop_s, workers=2)
    result["wall_s"] = time.perf_counter() - started
    (out / "sweep.json").write_text(json.dumps(result, indent=1))
    return result


def run_training(scenario: Scenario, out: Path, episodes: int) -> dict:
    from learning.train import train

    (out / f"{scenario.name}.toml").write_text(scenario.text)           # the variant, for the record
    result = train(scenario, episodes=episodes, workers=1, out_dir=out / "train", force=True)   # a rerun replaces it
    return {"episodes": result.episodes, "wall_s": result.wall_s, "global_step": result.global_step}


def experiment(name: str, omega: float, out: Path, episodes: int, sweep_stop_s: float,
               reuse_sweeps: bool = False) -> dict:
    from learning.plots import plot_learning_curve

    scenario = variant(name, omega)
    label = scenario.name
    folder = out / label
    folder.mkdir(parents=True, exist_ok=True)
    saved = folder / "sweep.json"
    if reuse_sweeps and saved.exists():        # fixed actions from the start: the CPG's relock plays no part
        print(f"... {label}: sweep from {saved}", flush=True)
        grid = json.loads(saved.read_text())
    else:
        print(f"... {label}: sweep", flush=True)
        grid = run_sweep(scenario, folder, sweep_stop_s)
    best = grid["best"]
    standing = [p for p in grid["points"] if not p["fell"]] or grid["points"]
    reference = max(p["settled_velocity_cm_per_s"] for p in standing)       # the best settled velocity
    print(f"... {label}: sweep best {reference:.2f} cm/s at {best['action']}; training", flush=True)
    trained = run_training(scenario, folder, episodes)
    records = trained["episodes"]
    final = records[-1].get("evaluation", {})
    top = best_evaluation(records)
    plot_learning_curve(records, folder, title=label, reference_cm_per_s=reference)
    marks = {"learned (last greedy)": final.get("mean_action", {})} if final.get("mean_action") else {}
    plot_sweep(grid, folder, marks)
    return {"name": label, "scenario": name, "omega": omega, "sweep_best": best, "sweep_best_settled": reference,
            "sweep_wall_s": grid["wall_s"],
            "training_wall_s": trained["wall_s"], "environment_steps": trained["global_step"],
            "episodes_to_95": episodes_to(records, 0.95 * reference) if reference > 0 else None,
            "final_evaluation": final, "best_evaluation": top,
            "evaluations": [{"episode": r["episode"], **r["evaluation"]} for r in records if "evaluation" in r]}


def stable_baselines3_run(out: Path, episodes: int, reference_cm_per_s: float) -> dict:
    """stable-baselines3's DDPG (its defaults, Gaussian action noise 0.1 as its docs show) on the same env, with
    our greedy evaluation after every episode."""
    import numpy as np
    from stable_baselines3 import DDPG
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.noise import NormalActionNoise

    from cosim.system import resolve
    from learning.config import parse_learning
    from learning.env import HexapodEnv
    from learning.evaluate import GreedyEvaluator

    scenario = variant("learn_tripod_flat", 3.14)
    config = parse_learning(scenario)
    env = HexapodEnv(resolve(scenario), config)
    evaluator = GreedyEvaluator(resolve(scenario), config)
    n_actions = env.action_space.shape[0]
    model = DDPG("MlpPolicy", env, seed=scenario.seed, verbose=0,
                 action_noise=NormalActionNoise(np.zeros(n_actions), 0.1 * np.ones(n_actions)))

    class Greedy:
        def act(self, obs: np.ndarray, explore: bool = False) -> np.ndarray:
            return model.predict(obs, deterministic=True)[0]

    evaluations: list[dict] = []

    class EveryEpisode(BaseCallback):
        def _on_step(self) -> bool:
            if self.locals["dones"][0]:
                evaluations.append({"episode": len(evaluations) + 1, **evaluator(Greedy())})
            return len(evaluations) < episodes

    started = time.perf_counter()
    model.learn(total_timesteps=episodes * config.episode_steps * 2, callback=EveryEpisode())
    wall = time.perf_counter() - started
    env.close()
    evaluator.close()
    records = [{"episode": e["episode"], "evaluation": e} for e in evaluations]
    return {"name": "sb3_ddpg_learn_tripod_flat_omega3.14", "training_wall_s": wall, "evaluations": evaluations,
            "episodes_to_95": episodes_to(records, 0.95 * reference_cm_per_s),
            "best_evaluation": best_evaluation(records), "final_evaluation": evaluations[-1] if evaluations else {}}


def variant_training(scenario: Scenario, out: Path, episodes: int, reference_cm_per_s: float | None = None
                     ) -> dict:
    """A training of a variant scenario in OUT/<its name>: curve, terminations, evaluations."""
    from learning.plots import plot_learning_curve

    label = scenario.name
    folder = out / label
    folder.mkdir(parents=True, exist_ok=True)
    trained = run_training(scenario, folder, episodes)
    records = trained["episodes"]
    plot_learning_curve(records, folder, title=label, reference_cm_per_s=reference_cm_per_s)
    reached = (episodes_to(records, 0.95 * reference_cm_per_s) if reference_cm_per_s and reference_cm_per_s > 0
               else None)
    return {"name": label, "training_wall_s": trained["wall_s"], "environment_steps": trained["global_step"],
            "terminations": dict(Counter(r.get("termination") or "none" for r in records)),
            "episodes_to_95": reached, "final_evaluation": records[-1].get("evaluation"),
            "best_evaluation": best_evaluation(records),
            "evaluations": [{"episode": r["episode"], **r["evaluation"]} for r in records if "evaluation" in r]}


def extended_run(out: Path, episodes: int) -> dict:
    """The four actions of EXTENDED_ACTIONS (the hip amplitude and the frequency too), tripod, flat, omega 3.14."""
    return variant_training(variant("learn_tripod_flat", 3.14, extended=True), out, episodes)


def without_realised_phase_run(out: Path, episodes: int, reference_cm_per_s: float) -> dict:
    """The ablation of the realised hip-knee phase in the observation: tripod on flat ground, omega = 3.14, the
    same seed and settings but `realised_phase = false` (the policy sees only its last action)."""
    scenario = variant("learn_tripod_flat", 3.14, changes={"learning.realised_phase": False},
                       suffix="_no_realised_phase")
    return variant_training(scenario, out, episodes, reference_cm_per_s)


def torque_limit_run(name: str, omega: float, factor: float, out: Path, episodes: int, reference: float) -> dict:
    """The same training with Table 7's torque limit at `factor` x the stall torque instead of 1.25 x: on sand the
    back-driven servos brake beyond 1.25 x at the first change of action (the limit is ours, the paper gives none)."""
    from components.robot.servo import ServoParameters

    limit = factor * ServoParameters().stall_torque_nm
    scenario = variant(name, omega, changes={"learning.safety.max_joint_torque_nm": limit}, suffix=f"_torque{factor:g}")
    return {**variant_training(scenario, out, episodes, reference), "torque_limit_nm": limit}


def stays_from(evaluations: list[dict], threshold_cm_per_s: float) -> int | None:
    """The first episode from which every greedy evaluation reaches the threshold (None if the last does not)."""
    first = None
    for e in evaluations:
        if e["settled_velocity_cm_per_s"] >= threshold_cm_per_s:
            first = first or int(e["episode"])
        else:
            first = None
    return first


def comparison_figure(curves: dict[str, list[dict]], reference_cm_per_s: float, path: Path, title: str) -> Path:
    """Greedy settled velocity per episode of several trainings on one task, with the sweep's best and 95 %."""
    from components.plotting import plt, save

    figure, axis = plt.subplots(figsize=(10, 5))
    for label, evaluations in curves.items():
        axis.plot([e["episode"] for e in evaluations], [e["settled_velocity_cm_per_s"] for e in evaluations],
                  "o-", ms=3, label=label)
    axis.axhline(reference_cm_per_s, color="k", ls=":", label=f"sweep's best ({reference_cm_per_s:.2f} cm/s)")
    axis.axhline(0.95 * reference_cm_per_s, color="gray", ls=":", label="95 % of it")
    axis.set(xlabel="episode", ylabel="greedy evaluation: velocity, second half (cm/s)", title=title)
    axis.legend(fontsize=8)
    return save(figure, path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=EPISODES)
    parser.add_argument("--sweep-stop", type=float, default=SWEEP_STOP_S)
    parser.add_argument("--only", nargs="*", default=None, help="experiment names (e.g. learn_tripod_flat_omega3.14, "
                                                                "sb3, extended, no_realised_phase)")
    parser.add_argument("--out", type=Path, default=ROOT / "runs" / "experiments")
    parser.add_argument("--reuse-sweeps", action="store_true", help="take DIR/NAME/sweep.json where it exists")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    results_path = args.out / "results.json"
    results = json.loads(results_path.read_text()) if results_path.exists() else {}

    def wanted(label: str) -> bool:
        return args.only is None or label in args.only

    def keep(key: str, value: dict) -> None:
        results[key] = value
        results_path.write_text(json.dumps(results, indent=1, default=float))
        print(f"=== {key}: {json.dumps({k: v for k, v in value.items() if k != 'evaluations'}, default=float)}",
              flush=True)

    for name in SCENARIOS:
        for omega in OMEGAS:
            label = variant(name, omega).name
            if wanted(label):
                keep(label, experiment(name, omega, args.out, args.episodes, args.sweep_stop, args.reuse_sweeps))
    if wanted("sb3"):
        reference = results.get("learn_tripod_flat_omega3.14", {}).get("sweep_best_settled", math.nan)
        keep("sb3", stable_baselines3_run(args.out, args.episodes, reference))
    if wanted("extended"):
        keep("extended", extended_run(args.out, args.episodes))
    for name in SCENARIOS:
        for omega in OMEGAS:
            key = f"{variant(name, omega).name}_torque1.5"
            if args.only is not None and key in args.only:
                reference = results.get(variant(name, omega).name, {}).get("sweep_best_settled", math.nan)
                keep(key, torque_limit_run(name, omega, 1.5, args.out, args.episodes, reference))
    if wanted("no_realised_phase"):
        reference = results.get("learn_tripod_flat_omega3.14", {}).get("sweep_best_settled", math.nan)
        keep("no_realised_phase", without_realised_phase_run(args.out, args.episodes, reference))


if __name__ == "__main__":
    main()
