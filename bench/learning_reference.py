"""Each learning task's reference optimum (learning-rigor issue, item 1): the best fixed action, scored exactly as a
learner's greedy episode is (the noise-free env, a 200-step episode from the scenario's start, the settled velocity
over its second half; an episode that ends on a safety event scores 0), found by a grid and then a local search
from the grid's best points; and the CPG default's score beside it.

    python -m bench.learning_reference [TASK ...] [--workers 2] [--force]   # then the table in learning/README.md
    python -m bench.learning_reference --table                               # only the table

Two actions (mu, phi_hk): the 6 x 12 grid of `hexapod sweep` (mu 0.5..3 by 0.5, phi_hk by 30 deg), then
Nelder-Mead (scipy) from its two best points, at most REFINE_EVALUATIONS each. Four actions (the extended task):
CMA-ES (`cma`) from the CPG default, then Nelder-Mead from its best. Every evaluation is kept in the result file
(bench/results/learning/TASK/reference.json), so the reference can be checked and the search's convergence seen.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from bench.learning_tasks import RESULTS_DIR, TASKS, Task, task, task_actions

#: Evaluations of one Nelder-Mead refinement.
REFINE_EVALUATIONS = 25
#: Grid points a refinement starts from.
REFINE_STARTS = 2
#: CMA-ES evaluations of the four-action search (before its Nelder-Mead polish).
CMA_EVALUATIONS = 120
#: The seed of the reference's scenario (the greedy episode has no reset noise: the seed does not change it).
REFERENCE_SEED = 1


def score(evaluation: dict) -> float:
    """What the benchmark compares: the greedy episode's settled velocity (cm/s), 0 if it did not run its whole
    length (a safety event or an instability ended it)."""
    return float(evaluation["settled_velocity_cm_per_s"]) if evaluation.get("completed") else 0.0


# ----------------------------------------------------------------------------- one process's evaluator

_EVALUATOR: dict = {}


def _evaluator(task_name: str) -> tuple:
    """This process's greedy evaluator of the task (built once per process)."""
    if _EVALUATOR.get("task") != task_name:
        from cosim.system import resolve
        from learning.config import parse_learning
        from learning.evaluate import GreedyEvaluator

        if "evaluator" in _EVALUATOR:
            _EVALUATOR["evaluator"].close()
        scenario = task(task_name).variant(REFERENCE_SEED)
        config = parse_learning(scenario)
        _EVALUATOR.update(task=task_name, config=config, evaluator=GreedyEvaluator(resolve(scenario), config))
    return _EVALUATOR["config"], _EVALUATOR["evaluator"]


def evaluate_fixed(task_name: str, values: dict[str, float]) -> dict:
    """One greedy episode of a fixed action (input -> value): the evaluation and its score."""
    from learning.evaluate import FixedAction

    config, evaluator = _evaluator(task_name)
    evaluation = evaluator(FixedAction(config, values))
    return {"action": values, "score": score(evaluation), **evaluation}


# ----------------------------------------------------------------------------- searches

def _normalised(task_name: str, values: dict[str, float]) -> np.ndarray:
    return np.array([spec.normalized(values[spec.input]) for spec in task_actions(task_name)])


def _values(task_name: str, x: np.ndarray) -> dict[str, float]:
    """Input values of a normalised point; a whole-circle action wraps, the others are clipped to their range."""
    values = {}
    for spec, xi in zip(task_actions(task_name), x, strict=True):
        xi = ((xi + 1) % 2) - 1 if spec.circular else min(max(float(xi), -1.0), 1.0)
        values[spec.input] = spec.value(float(xi))
    return values


def nelder_mead(task_name: str, start: dict[str, float], evaluations: int, step: float = 0.1) -> list[dict]:
    """A Nelder-Mead search (scipy) from `start` in the normalised action box (the initial simplex `step` wide in
    each coordinate: 0.125 in mu, 18 deg in phi_hk); every evaluation, in order."""
    from scipy.optimize import minimize

    x0 = _normalised(task_name, start)
    simplex = np.vstack([x0] + [x0 + step * np.eye(len(x0))[i] * (-1 if x0[i] > 1 - step else 1)
                                for i in range(len(x0))])
    history: list[dict] = []
    seen: dict[tuple, float] = {}

    def objective(x: np.ndarray) -> float:
        values = _values(task_name, x)
        key = tuple(round(v, 12) for v in values.values())
        if key not in seen:
            if len(history) >= evaluations:
                return 0.0                   # out of budget: scipy stops at maxfev; this only guards its last call
            result = evaluate_fixed(task_name, values)
            history.append(result)
            seen[key] = result["score"]
        return -seen[key]

    minimize(objective, x0, method="Nelder-Mead",
             options={"initial_simplex": simplex, "maxfev": evaluations, "xatol": 1e-3, "fatol": 0.01})
    return history


def cma_search(task_name: str, start: dict[str, float], evaluations: int,
               evaluate_many: Callable[[list[dict[str, float]]], list[dict]], seed: int = 1) -> list[dict]:
    """CMA-ES (`cma`) over the normalised action box from `start` (sigma 0.3), each generation's candidates
    through `evaluate_many` (a process pool); every evaluation."""
    import cma

    options = {"bounds": [-1, 1], "seed": seed, "maxfevals": evaluations, "verbose": -9}
    strategy = cma.CMAEvolutionStrategy(_normalised(task_name, start), 0.3, options)
    history: list[dict] = []
    while not strategy.stop() and len(history) < evaluations:
        candidates = strategy.ask()
        results = evaluate_many([_values(task_name, np.asarray(x)) for x in candidates])
        history += results
        strategy.tell(candidates, [-r["score"] for r in results])
    return history


def grid_points(t: Task) -> list[dict[str, float]]:
    """The sweep's default grid of a two-action task (learning.sweep.grid_axes)."""
    from cosim.system import resolve
    from learning.sweep import grid_axes

    first, second = grid_axes(resolve(t.variant(REFERENCE_SEED)))
    return [{first.input: float(a), second.input: float(b)} for a in first.values for b in second.values]


def reference(task_name: str, workers: int = 2, progress: Callable[[str], None] = print) -> dict:
    """The task's reference search (module docstring): every evaluation, the best, the CPG default's."""
    t = task(task_name)
    started = time.perf_counter()
    with ProcessPoolExecutor(max_workers=workers) as pool:
        default = pool.submit(evaluate_fixed, task_name, t.default_action())
        if t.extended:
            progress(f"{task_name}: CMA-ES, {CMA_EVALUATIONS} evaluations")
            def evaluate_many(points: list[dict[str, float]]) -> list[dict]:
                return list(pool.map(evaluate_fixed, [task_name] * len(points), points))

            stages = {"cma": cma_search(task_name, t.default_action(), CMA_EVALUATIONS, evaluate_many)}
            best = max(stages["cma"], key=lambda r: r["score"])
            progress(f"{task_name}: CMA-ES best {best['score']:.2f} cm/s; Nelder-Mead")
            stages["nelder_mead"] = pool.submit(nelder_mead, task_name, best["action"], REFINE_EVALUATIONS).result()
        else:
            points = grid_points(t)
            progress(f"{task_name}: grid of {len(points)}")
            grid = list(pool.map(evaluate_fixed, [task_name] * len(points), points))
            starts = sorted(grid, key=lambda r: -r["score"])[:REFINE_STARTS]
            progress(f"{task_name}: grid best {starts[0]['score']:.2f} cm/s; Nelder-Mead from {len(starts)} points")
            refined = [pool.submit(nelder_mead, task_name, s["action"], REFINE_EVALUATIONS) for s in starts]
            stages = {"grid": grid, **{f"nelder_mead_{i + 1}": f.result() for i, f in enumerate(refined)}}
        default_result = default.result()
    everything = [r for stage in stages.values() for r in stage]
    best = max(everything, key=lambda r: r["score"])
    # what the learners are paid for: the fixed action of the highest return, and its score (where the reward's
    # costs, e.g. the heading's, pull away from the fastest action, a learner's 95 % of the reference may not exist)
    best_return = max(everything, key=lambda r: r["return"])
    stage_best = {name: max(r["score"] for r in stage) for name, stage in stages.items()}
    from learning.config import parse_learning

    reward = dataclasses.asdict(parse_learning(t.variant(REFERENCE_SEED)).reward)
    return {"task": task_name, "scenario": t.scenario, "omega_rad_per_s": t.omega_rad_per_s, "extended": t.extended,
            "reward": reward,
            "best": best, "reference_cm_per_s": best["score"], "best_return": best_return,
            "best_return_cm_per_s": best_return["score"], "default": default_result,
            "default_cm_per_s": default_result["score"],
            "default_fraction": default_result["score"] / best["score"] if best["score"] > 0 else math.nan,
            "stage_best_cm_per_s": stage_best, "evaluations": sum(len(s) for s in stages.values()),
            "wall_s": time.perf_counter() - started, "stages": stages}


def best_return_at(reference: dict, torque_cost: float) -> dict:
    """The recorded evaluation of the highest return with the torque cost's weight at `torque_cost` instead of
    the one the search ran with (the term is linear in its weight; the other terms do not depend on it)."""
    recorded = reference["reward"]["torque_cost"]

    def reweighted(e: dict) -> float:
        torque = e["reward_terms"]["torque"]
        return e["return"] - torque + (torque * torque_cost / recorded if recorded else 0.0)

    everything = [e for stage in reference["stages"].values() for e in stage]
    if recorded == 0 and torque_cost != 0:
        raise ValueError("the reference ran without a torque cost: its evaluations cannot be reweighted")
    return max(everything, key=reweighted)


def check_reward(reference: dict, reward: dict) -> None:
    """ValueError unless the reference ran with `reward` but for the torque weight (which best_return_at
    reweights)."""
    differ = [k for k, v in reward.items() if k != "torque_cost" and reference["reward"].get(k) != v]
    if differ:
        raise ValueError(f"{reference['task']}: its reference ran with another reward ({', '.join(differ)}): "
                         f"run python -m bench.learning_reference {reference['task']} --force")


def reference_path(task_name: str) -> Path:
    return RESULTS_DIR / task_name / "reference.json"


def load_reference(task_name: str) -> dict:
    return json.loads(reference_path(task_name).read_text())


README = Path(__file__).resolve().parents[1] / "learning" / "README.md"


def _action_text(action: dict[str, float]) -> str:
    return ", ".join(f"{name.split('.')[-1]} {math.degrees(v):.0f} deg" if name == "cpg.phi_hk"
                     else f"{name.split('.')[-1]} {v:.2f}" for name, v in action.items())


def references_markdown() -> str:
    """learning/README.md's table of every committed reference: the best fixed action, the CPG default's score
    and its share, the score of the fixed action of the highest return under today's reward (what a learner is
    paid for), the search's size."""
    from learning.config import parse_learning

    lines = ["| task | reference (cm/s) | at | CPG default (cm/s) | default / reference | the reward's best fixed "
             "action (cm/s) | evaluations |", "|---|---|---|---|---|---|---|"]
    for name in TASKS:
        if not reference_path(name).exists():
            lines.append(f"| {name} | not searched yet | | | | | |")
            continue
        r = load_reference(name)
        reward = dataclasses.asdict(parse_learning(task(name).variant(REFERENCE_SEED)).reward)
        check_reward(r, reward)
        paid = score(best_return_at(r, reward["torque_cost"]))
        lines.append(f"| {name} | {r['reference_cm_per_s']:.2f} | {_action_text(r['best']['action'])} | "
                     f"{r['default_cm_per_s']:.2f} | {100 * r['default_fraction']:.0f} % | {paid:.2f} | "
                     f"{r['evaluations']} |")
    return "\n".join(lines)


def write_table() -> None:
    from components import doc_blocks

    README.write_text(doc_blocks.replace(README.read_text(), "learning", "references", references_markdown()))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("tasks", nargs="*", metavar="TASK",
                        help=f"tasks (default: all: {', '.join(TASKS)})")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--force", action="store_true", help="search again where a result file exists")
    parser.add_argument("--table", action="store_true", help="only rewrite learning/README.md's table")
    args = parser.parse_args()
    unknown = [name for name in args.tasks if name not in TASKS]
    if unknown:                  # (checked here: argparse rejects an empty list against `choices` with nargs="*")
        parser.error(f"no task {', '.join(unknown)}; the tasks are: {', '.join(TASKS)}")
    if args.table:
        write_table()
        return
    for name in args.tasks or list(TASKS):
        path = reference_path(name)
        if path.exists() and not args.force:
            print(f"{name}: {path} exists (--force searches again)")
            continue
        result = reference(name, args.workers)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(result, indent=1, default=float))
        print(f"{name}: reference {result['reference_cm_per_s']:.2f} cm/s at {result['best']['action']}, default "
              f"{result['default_cm_per_s']:.2f} ({100 * result['default_fraction']:.0f} %), "
              f"{result['evaluations']} evaluations, {result['wall_s']:.0f} s", flush=True)
    write_table()


if __name__ == "__main__":
    main()
