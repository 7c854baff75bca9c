"""One long run (learning-rigor issue, item 5): our DDPG on one benchmark task for the paper's whole schedule
(Sec. 5.1: 1400 episodes of 200 steps, 280,000 training steps; a greedy episode after every 10 episodes' worth of
steps), to see whether the policy stays, collapses or improves after the benchmark's 30 blocks.

    python -m bench.learning_long_run sand_paper_omega3.14 [--blocks 1400] [--workers 2] [--summary-only]

The budget is steps, as in the benchmark (bench/learners.py): 1400 blocks of one whole episode's steps; on the
sands a safety event ends most training episodes within a few steps, and 1400 episodes would be a few thousand
steps. The training runs in runs/learning_long_run/TASK with a checkpoint every 50 blocks (and one on Ctrl-C or
SIGTERM); run again, it resumes from the newest there, so the schedule can span sessions. At the end it writes
bench/results/learning/TASK/long_run.json (every training episode's velocity, termination and reward terms, every
greedy episode), the figure docs/results/learning_long_run_TASK.png and the block in learning/README.md, which
`tests/unit/test_learning_results.py` holds to the file.
"""

from __future__ import annotations

import argparse
import functools
import json
import re
from pathlib import Path

from bench.learning_stats import stays_from
from bench.learning_tasks import RESULTS_DIR, ROOT, TASKS, task

BLOCKS = 1400                       #: the paper's schedule (Sec. 5.1), in blocks of one episode's steps
EVALUATE_EVERY = 10                 #: blocks between greedy episodes (the scenarios' evaluate_every, in steps)
CHECKPOINT_EVERY = 50               #: blocks between checkpoints (the scenarios' checkpoint_every)
SEED = 1
RUNS_DIR = ROOT / "runs" / "learning_long_run"
FIGURES_DIR = ROOT / "docs" / "results"
README = ROOT / "learning" / "README.md"
#: Kept per training episode (the rest is in the checkpoints).
TRAINING_KEYS = ("episode", "worker", "global_step", "return", "steps", "termination", "forward_velocity_cm_per_s",
                 "lateral_drift_cm", "heading_change_deg", "reward_terms", "mean_action", "wall_s")
#: The greedy episode's keys kept.
GREEDY_KEYS = ("steps", "completed", "termination", "settled_velocity_cm_per_s", "forward_velocity_cm_per_s",
               "mean_action", "action_spread", "lateral_drift_cm", "heading_change_deg")


def result_path(task_name: str) -> Path:
    return RESULTS_DIR / task_name / "long_run.json"


def newest_checkpoint(folder: Path, block_steps: int = 200) -> Path | None:
    """The checkpoint of the most steps in `folder` (checkpoint-B by its block number B; interrupted and final by
    their contents; a tie goes to the one read from its contents), None if there is none. A finished run resumes
    from its final one (nothing left to train)."""
    from learning.checkpoint import SUFFIX, Checkpoint

    found: dict[Path, tuple[int, int]] = {}
    for path in folder.glob(f"checkpoint-*{SUFFIX}"):
        numbered = re.fullmatch(rf"checkpoint-(\d+){re.escape(SUFFIX)}", path.name)
        if numbered:                                  # not the policy file beside it
            found[path] = (int(numbered.group(1)) * block_steps, 0)
    for name in ("interrupted", "final"):
        if (folder / f"{name}{SUFFIX}").exists():
            found[folder / f"{name}{SUFFIX}"] = (Checkpoint.load(folder / f"{name}{SUFFIX}").global_step, 1)
    return max(found, key=lambda path: found[path]) if found else None


def train_long(task_name: str, blocks: int, workers: int) -> dict:
    """Train (or resume) the long run for `blocks` blocks of steps; its result as written to the file."""
    from cosim.system import resolve
    from learning.backends import LocalRollouts, make_env
    from learning.checkpoint import SUFFIX, Checkpoint, training_meta
    from learning.config import parse_learning
    from learning.evaluate import GreedyEvaluator
    from learning.output_dir import exclusive
    from learning.train import Trainer

    scenario = task(task_name).variant(SEED)
    config = parse_learning(scenario)
    steps = config.episode_steps
    folder = RUNS_DIR / task_name
    with exclusive(folder, "long run"):
        resume = newest_checkpoint(folder, steps)
        checkpoint = Checkpoint.load(resume) if resume else None
        k = checkpoint.workers if checkpoint else workers
        print(f"{task_name}: {blocks} blocks of {steps} steps, {k} workers, "
              + (f"resuming from {resume.name}" if resume else "from the start"), flush=True)
        rollouts = LocalRollouts([functools.partial(make_env, scenario, i) for i in range(k)])
        evaluator = GreedyEvaluator(resolve(scenario), config)
        try:
            trainer = Trainer(rollouts, config.ddpg, scenario.seed, config.action_period_s,
                              meta=training_meta(scenario, config, k))
            if checkpoint is not None:
                trainer.restore(checkpoint)
            done = [max((r.get("block", 0) for r in trainer.state.episodes), default=0)]

            def after_round(state: object) -> None:
                block = trainer.state.global_step // steps
                if block < done[0] + EVALUATE_EVERY:
                    return
                last = trainer.state.episodes[-1]          # an episode ends in every 200 rounds of each worker
                if "evaluation" in last:
                    raise RuntimeError(f"no training episode ended in blocks {done[0]}..{block}")
                last["evaluation"], last["block"] = evaluator(trainer.learner), block
                done[0] = block
                print(f"block {block}/{blocks}: greedy {score(last['evaluation']):.2f} cm/s, "
                      f"{len(trainer.state.episodes)} training episodes", flush=True)
                if block % CHECKPOINT_EVERY == 0 and block < blocks:
                    trainer.save(folder / f"checkpoint-{block}{SUFFIX}")

            finished = trainer.run_steps(blocks * steps, after_round)
            trainer.save(folder / (("final" if finished else "interrupted") + SUFFIX))
        finally:
            rollouts.close()
            evaluator.close()
    if not finished:
        raise SystemExit(f"interrupted at block {trainer.state.global_step // steps}: run again to resume")
    episodes = trainer.state.episodes
    return {"task": task_name, "seed": SEED, "blocks": blocks, "block_steps": steps, "workers": k,
            "evaluate_every_blocks": EVALUATE_EVERY, "wall_s": trainer.state.wall_s,
            "training": [{key: r[key] for key in TRAINING_KEYS if key in r} for r in episodes],
            "greedy": [{"block": r["block"], **{key: r["evaluation"][key] for key in GREEDY_KEYS
                                                if key in r["evaluation"]}} for r in episodes if "evaluation" in r]}


def score(greedy: dict) -> float:
    from bench.learning_reference import score as reference_score

    return reference_score(greedy) if greedy else float("nan")


def summarise(run: dict, reference_cm_per_s: float, level: float = 0.95) -> dict:
    """What the long run shows: the greedy score over the schedule against the reference's `level`."""
    if not run["greedy"]:
        raise ValueError(f"{run['task']}: the long run has no greedy episode")
    blocks = [g["block"] for g in run["greedy"]]
    scores = [score(g) for g in run["greedy"]]
    first = next((b for b, s in zip(blocks, scores, strict=True) if s >= level * reference_cm_per_s), None)
    stay = stays_from(scores, level * reference_cm_per_s)
    after = [s for b, s in zip(blocks, scores, strict=True) if first is not None and b > first]
    torque = sum(1 for r in run["training"] if r.get("termination") == "joint torque")
    return {"greedy_evaluations": len(scores), "first_at_level_block": first,
            "stays_at_level_from_block": blocks[stay - 1] if stay is not None else None,
            "best_greedy_cm_per_s": max(scores), "last_greedy_cm_per_s": scores[-1],
            "mean_of_last_10_greedy_cm_per_s": sum(scores[-10:]) / len(scores[-10:]),
            "greedy_below_half_after_first_at_level": sum(1 for s in after if s < 0.5 * reference_cm_per_s),
            "training_episodes_ending_on_torque": torque, "training_episodes": len(run["training"]),
            "reference_cm_per_s": reference_cm_per_s, "level": level}


def markdown(task_name: str, run: dict, s: dict) -> str:
    def at(block: int | None) -> str:
        return "never" if block is None else f"block {block}"

    hours = run["wall_s"] / 3600
    return (f"**{task_name}**, seed {run['seed']}, {run['blocks']} blocks of {run['block_steps']} training steps on "
            f"{run['workers']} workers ({hours:.1f} h), a greedy episode every {run['evaluate_every_blocks']} blocks "
            f"({s['greedy_evaluations']} of them); reference {s['reference_cm_per_s']:.2f} cm/s. First greedy "
            f"episode at {100 * s['level']:.0f} % of it: {at(s['first_at_level_block'])}; stays there to the end "
            f"(3 greedy episodes or more) from {at(s['stays_at_level_from_block'])}; greedy episodes below half the "
            f"reference after the first at the level: {s['greedy_below_half_after_first_at_level']}. Best greedy "
            f"{s['best_greedy_cm_per_s']:.2f} cm/s, last {s['last_greedy_cm_per_s']:.2f}, mean of the last 10 "
            f"{s['mean_of_last_10_greedy_cm_per_s']:.2f}. Training episodes ending on the torque event: "
            f"{s['training_episodes_ending_on_torque']} of {s['training_episodes']}.\n\n"
            f"![long run](../docs/results/learning_long_run_{task_name}.png)")


def plot(task_name: str, run: dict, s: dict) -> Path:
    import numpy as np

    from components.plotting import plt, save

    figure, (top, bottom) = plt.subplots(2, 1, figsize=(10, 7), sharex=True)
    steps = run["block_steps"]
    at_block = np.array([r["global_step"] / steps for r in run["training"]])     # where each episode ended
    velocity = np.array([r.get("forward_velocity_cm_per_s", np.nan) for r in run["training"]])
    ended = np.array([bool(r.get("termination")) for r in run["training"]])
    top.plot(at_block[~ended], velocity[~ended], ".", ms=2, color="0.6", label="training episode (whole)")
    top.plot(at_block[ended], velocity[ended], "x", ms=3, color="tab:red", label="training episode (ended early)")
    top.plot([g["block"] for g in run["greedy"]], [score(g) for g in run["greedy"]], "-o", ms=3,
             label="greedy episode")
    top.axhline(s["reference_cm_per_s"], color="k", ls=":", label=f"reference ({s['reference_cm_per_s']:.2f})")
    top.axhline(s["level"] * s["reference_cm_per_s"], color="gray", ls=":", label=f"{100 * s['level']:.0f} % of it")
    top.set(ylabel="velocity (cm/s)", title=f"{task_name}: {run['blocks']} blocks of {steps} steps, seed {run['seed']}")
    top.legend(fontsize=8)
    torque = np.array([1.0 if r.get("termination") == "joint torque" else 0.0 for r in run["training"]])
    window = min(50, len(torque))
    bottom.plot(at_block[window - 1:], np.convolve(torque, np.ones(window) / window, "valid"))
    bottom.set(xlabel=f"training steps / {steps} (block)", ylim=(-0.02, 1.02),
               ylabel=f"torque-event endings\n(share of the last {window} episodes)")
    return save(figure, FIGURES_DIR / f"learning_long_run_{task_name}.png")


def write_outputs(task_name: str, run: dict | None = None) -> dict:
    from components import doc_blocks

    path = result_path(task_name)
    if run is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(run, indent=1, default=float))
    if not path.exists():
        raise SystemExit(f"no long run of {task_name} ({path}): run python -m bench.learning_long_run {task_name}")
    run = json.loads(path.read_text())
    s = summarise(run, _reference(task_name))
    plot(task_name, run, s)
    README.write_text(doc_blocks.replace(README.read_text(), "learning", "long-run", markdown(task_name, run, s)))
    return s


def _reference(task_name: str) -> float:
    from bench.learning_reference import load_reference, reference_path

    if not reference_path(task_name).exists():
        raise SystemExit(f"no reference for {task_name}: run python -m bench.learning_reference {task_name} first")
    return load_reference(task_name)["reference_cm_per_s"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("task", choices=list(TASKS))
    parser.add_argument("--blocks", type=int, default=BLOCKS, help="the budget in blocks of one episode's steps")
    parser.add_argument("--workers", type=int, default=2, help="rollout workers (a resumed run keeps its own)")
    parser.add_argument("--summary-only", action="store_true", help="no training: the figure and the block")
    args = parser.parse_args()
    _reference(args.task)                              # before hours of training, not after
    run = None if args.summary_only else train_long(args.task, args.blocks, args.workers)
    print(json.dumps(write_outputs(args.task, run), indent=1))


if __name__ == "__main__":
    main()
