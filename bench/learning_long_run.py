"""One long run (learning-rigor issue, item 5): our DDPG on one benchmark task for the paper's whole schedule
(Sec. 5.1: 1400 episodes of 200 steps, a greedy episode after every 10th), to see whether the policy stays, collapses
or improves after the 30 episodes the benchmark gives every learner.

    python -m bench.learning_long_run sand_paper_omega3.14 [--episodes 1400] [--workers 2] [--summary-only]

The training runs in runs/learning_long_run/TASK (checkpoints every 50 episodes); run again, it resumes from the
newest checkpoint there, so the schedule can span sessions. At the end it writes
bench/results/learning/TASK/long_run.json (every training episode's velocity, termination and reward terms, every
greedy episode), the figure docs/results/learning_long_run_TASK.png and the block in learning/README.md, which
`tests/unit/test_learning_results.py` holds to the file.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import re
from pathlib import Path

from bench.learning_stats import stays_from
from bench.learning_tasks import RESULTS_DIR, ROOT, TASKS, task

EPISODES = 1400                     #: the paper's schedule (Sec. 5.1)
EVALUATE_EVERY = 10                 #: a greedy episode after every 10th (the scenarios' own setting)
SEED = 1
RUNS_DIR = ROOT / "runs" / "learning_long_run"
FIGURES_DIR = ROOT / "docs" / "results"
README = ROOT / "learning" / "README.md"
#: Kept per training episode (the rest is in the run's training log).
TRAINING_KEYS = ("episode", "worker", "return", "steps", "termination", "forward_velocity_cm_per_s",
                 "lateral_drift_cm", "heading_change_deg", "reward_terms", "mean_action", "wall_s")
#: The greedy episode's keys kept.
GREEDY_KEYS = ("steps", "completed", "termination", "settled_velocity_cm_per_s", "forward_velocity_cm_per_s",
               "mean_action", "action_spread", "lateral_drift_cm", "heading_change_deg")


def result_path(task_name: str) -> Path:
    return RESULTS_DIR / task_name / "long_run.json"


def newest_checkpoint(folder: Path) -> Path | None:
    """The checkpoint of the most episodes in `folder` (checkpoint-N by its name; interrupted and final by their
    contents), None if there is none; a finished run resumes from its final one (nothing left to train)."""
    from learning.checkpoint import SUFFIX, Checkpoint

    found: dict[Path, int] = {}
    for path in folder.glob(f"checkpoint-*{SUFFIX}"):
        numbered = re.fullmatch(rf"checkpoint-(\d+){re.escape(SUFFIX)}", path.name)
        if numbered:                                  # not the policy file beside it
            found[path] = int(numbered.group(1))
    for name in ("interrupted", "final"):
        if (folder / f"{name}{SUFFIX}").exists():
            found[folder / f"{name}{SUFFIX}"] = len(Checkpoint.load(folder / f"{name}{SUFFIX}").episodes)
    return max(found, key=lambda path: found[path]) if found else None


def train_long(task_name: str, episodes: int, workers: int) -> dict:
    """Train (or resume) the long run; its result as written to the file."""
    from learning.train import train

    t = task(task_name)
    t = dataclasses.replace(t, changes={**t.changes, "learning.evaluate_every": EVALUATE_EVERY,
                                        "learning.workers": workers})
    folder = RUNS_DIR / task_name
    resume = newest_checkpoint(folder) if folder.exists() else None
    print(f"{task_name}: {episodes} episodes, {workers} workers, "
          + (f"resuming from {resume.name}" if resume else "from the start"), flush=True)

    def progress(record: dict, target: int) -> None:
        if record["episode"] % EVALUATE_EVERY == 0:
            greedy = record.get("evaluation", {})
            print(f"episode {record['episode']}/{target}: training {record.get('termination') or 'completed'}, "
                  f"greedy {score(greedy):.2f} cm/s, {record['wall_s']:.0f} s", flush=True)

    result = train(None if resume else t.variant(SEED, episodes), episodes=episodes, out_dir=folder, resume=resume,
                   progress=progress, force=resume is None)
    if result.interrupted:
        raise SystemExit(f"interrupted at episode {len(result.episodes)}: run again to resume")
    return {"task": task_name, "seed": SEED, "episodes": episodes, "workers": workers,
            "evaluate_every": EVALUATE_EVERY, "wall_s": result.wall_s,
            "training": [{k: r[k] for k in TRAINING_KEYS if k in r} for r in result.episodes],
            "greedy": [{"episode": r["episode"], **{k: r["evaluation"][k] for k in GREEDY_KEYS if k in r["evaluation"]}}
                       for r in result.episodes if "evaluation" in r]}


def score(greedy: dict) -> float:
    from bench.learning_reference import score as reference_score

    return reference_score(greedy) if greedy else float("nan")


def summarise(run: dict, reference_cm_per_s: float, level: float = 0.95) -> dict:
    """What the long run shows: the greedy score over the schedule against the reference's `level`."""
    episodes = [g["episode"] for g in run["greedy"]]
    scores = [score(g) for g in run["greedy"]]
    first = next((e for e, s in zip(episodes, scores, strict=True) if s >= level * reference_cm_per_s), None)
    stay = stays_from(scores, level * reference_cm_per_s)
    after = [s for e, s in zip(episodes, scores, strict=True) if first is not None and e > first]
    torque = sum(1 for r in run["training"] if r.get("termination") == "joint torque")
    return {"greedy_evaluations": len(scores), "first_at_level_episode": first,
            "stays_at_level_from_episode": episodes[stay - 1] if stay is not None else None,
            "best_greedy_cm_per_s": max(scores), "last_greedy_cm_per_s": scores[-1],
            "mean_of_last_10_greedy_cm_per_s": sum(scores[-10:]) / len(scores[-10:]),
            "greedy_below_half_after_first_at_level": sum(1 for s in after if s < 0.5 * reference_cm_per_s),
            "training_episodes_ending_on_torque": torque, "training_episodes": len(run["training"]),
            "reference_cm_per_s": reference_cm_per_s, "level": level}


def markdown(task_name: str, run: dict, s: dict) -> str:
    def at(episode: int | None) -> str:
        return "never" if episode is None else f"episode {episode}"

    hours = run["wall_s"] / 3600
    return (f"**{task_name}**, seed {run['seed']}, {run['episodes']} episodes on {run['workers']} workers "
            f"({hours:.1f} h), a greedy episode after every {run['evaluate_every']}th "
            f"({s['greedy_evaluations']} of them); reference {s['reference_cm_per_s']:.2f} cm/s. First greedy "
            f"episode at {100 * s['level']:.0f} % of it: {at(s['first_at_level_episode'])}; stays there to the end "
            f"(3 greedy episodes or more) from {at(s['stays_at_level_from_episode'])}; greedy episodes below half the "
            f"reference after the first at the level: {s['greedy_below_half_after_first_at_level']}. Best greedy "
            f"{s['best_greedy_cm_per_s']:.2f} cm/s, last {s['last_greedy_cm_per_s']:.2f}, mean of the last 10 "
            f"{s['mean_of_last_10_greedy_cm_per_s']:.2f}. Training episodes ending on the torque event: "
            f"{s['training_episodes_ending_on_torque']} of {s['training_episodes']}.\n\n"
            f"![long run](../docs/results/learning_long_run_{task_name}.png)")


def plot(task_name: str, run: dict, s: dict) -> Path:
    import numpy as np

    from components.plotting import plt, save

    figure, (top, bottom) = plt.subplots(2, 1, figsize=(10, 7), sharex=True)
    velocity = np.array([r.get("forward_velocity_cm_per_s", np.nan) for r in run["training"]])
    ended = np.array([bool(r.get("termination")) for r in run["training"]])
    episodes = np.arange(1, len(velocity) + 1)
    top.plot(episodes[~ended], velocity[~ended], ".", ms=2, color="0.6", label="training episode (whole)")
    top.plot(episodes[ended], velocity[ended], "x", ms=3, color="tab:red", label="training episode (ended early)")
    top.plot([g["episode"] for g in run["greedy"]], [score(g) for g in run["greedy"]], "-o", ms=3,
             label="greedy episode")
    top.axhline(s["reference_cm_per_s"], color="k", ls=":", label=f"reference ({s['reference_cm_per_s']:.2f})")
    top.axhline(s["level"] * s["reference_cm_per_s"], color="gray", ls=":", label=f"{100 * s['level']:.0f} % of it")
    top.set(ylabel="settled velocity (cm/s)", title=f"{task_name}: {run['episodes']} episodes, seed {run['seed']}")
    top.legend(fontsize=8)
    torque = np.array([1.0 if r.get("termination") == "joint torque" else 0.0 for r in run["training"]])
    window = min(50, len(torque))
    bottom.plot(episodes[window - 1:], np.convolve(torque, np.ones(window) / window, "valid"))
    bottom.set(xlabel="episode", ylabel=f"torque-event endings\n(share over {window} episodes)", ylim=(-0.02, 1.02))
    return save(figure, FIGURES_DIR / f"learning_long_run_{task_name}.png")


def write_outputs(task_name: str, run: dict | None = None) -> dict:
    from bench.learning_reference import load_reference
    from components import doc_blocks

    path = result_path(task_name)
    if run is not None:
        path.write_text(json.dumps(run, indent=1, default=float))
    run = json.loads(path.read_text())
    s = summarise(run, load_reference(task_name)["reference_cm_per_s"])
    plot(task_name, run, s)
    README.write_text(doc_blocks.replace(README.read_text(), "learning", "long-run", markdown(task_name, run, s)))
    return s


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("task", choices=list(TASKS))
    parser.add_argument("--episodes", type=int, default=EPISODES)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--summary-only", action="store_true", help="no training: the figure and the block")
    args = parser.parse_args()
    run = None if args.summary_only else train_long(args.task, args.episodes, args.workers)
    print(json.dumps(write_outputs(args.task, run), indent=1))


if __name__ == "__main__":
    main()
