"""`hexapod train`, `evaluate` and `sweep`: the learning layer's commands.

Parsers import nothing heavy; each command imports torch and the co-simulation when it runs.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from rich.markup import escape
from rich.table import Table

from components.errors import HexapodError, ScenarioError
from hexapod_cli.output import (
    check_learning_section,
    console,
    metrics_table,
    print_error,
    writable,
    write_json,
)

if TYPE_CHECKING:
    from learning.checkpoint import Checkpoint


def add_parsers(commands: argparse._SubParsersAction) -> dict[str, Callable[[argparse.Namespace], int]]:
    """Add train, evaluate and sweep; their handlers by name."""
    train = commands.add_parser("train", help="DDPG on a learning scenario (progress, training log, checkpoints)",
                                description="Train the CPG's limb-layer actions with DDPG (paper Sec. 4-5).")
    train.add_argument("scenario", type=Path, help="a learning scenario (scenarios/learn_*.toml)")
    train.add_argument("--episodes", type=int, metavar="N", help="stop after N episodes (default: the scenario's)")
    train.add_argument("--workers", type=int, metavar="K", help="rollout worker processes (default: the scenario's)")
    train.add_argument("--out", type=Path, metavar="DIR", help="training log and checkpoints (default runs/<name>)")
    train.add_argument("--resume", type=Path, metavar="CKPT", help="continue exactly where a checkpoint left off")
    train.add_argument("--json", type=Path, metavar="PATH", help="also write a summary as JSON")
    train.add_argument("--force", action="store_true",
                       help="write into a non-empty --out (without it a new training refuses to mix its files)")
    _backend_arguments(train, "the rollout workers")

    evaluate = commands.add_parser("evaluate", help="run a trained policy for one episode (run log, summary)",
                                   description="Run a checkpoint's policy deterministically for one episode.")
    evaluate.add_argument("checkpoint", type=Path, metavar="CKPT",
                          help="a checkpoint of hexapod train, or its policy file (NAME.policy.safetensors)")
    evaluate.add_argument("--scenario", type=Path, help="another scenario with the same actions (default: the "
                                                        "training scenario)")
    evaluate.add_argument("--out", type=Path, metavar="LOG", help="run log (default logs/<scenario>-<time>.mcap)")
    evaluate.add_argument("--no-log", action="store_true", help="do not write a log")
    evaluate.add_argument("--json", type=Path, metavar="PATH", help="also write the summary as JSON")
    evaluate.add_argument("--force", action="store_true", help="overwrite an existing --json file")
    evaluate.add_argument("--large-log", action="store_true", help="log even when the log is expected to pass 10 GB")

    sweep = commands.add_parser("sweep", help="fixed-action runs over a grid (velocity and energy surfaces)",
                                description="Run the scenario at every point of a grid of its two declared "
                                            "actions (Fig. 14): table, plots, JSON.")
    sweep.add_argument("scenario", type=Path, help="a scenario with a [learning] section (two actions)")
    sweep.add_argument("--mu", metavar="A:B:N", help="first action's grid (default: its declared range, 6 points)")
    sweep.add_argument("--phase", metavar="A:B:N", help="second action's grid, in degrees for a phase (default: "
                                                        "the whole declared range, 12 points)")
    sweep.add_argument("--stop-time", type=float, metavar="S", help="run length (default: the scenario's stop)")
    sweep.add_argument("--workers", type=int, default=2, metavar="K", help="parallel processes (default 2)")
    sweep.add_argument("--out", type=Path, metavar="DIR", help="plots (default runs/<name>-sweep)")
    sweep.add_argument("--json", type=Path, metavar="PATH", help="also write the points and the best as JSON")
    sweep.add_argument("--force", action="store_true", help="overwrite an existing --json file")
    _backend_arguments(sweep, "the grid points")
    return {"train": command_train, "evaluate": command_evaluate, "sweep": command_sweep}


def _backend_arguments(parser: argparse.ArgumentParser, what: str) -> None:
    parser.add_argument("--backend", choices=("local", "ray"), default="local",
                        help=f"where {what} run: local processes (default) or Ray (the ray extra)")
    parser.add_argument("--address", metavar="ADDR", help="with --backend ray: an existing Ray cluster "
                                                          "(e.g. ray://head:10001 or auto); default a local one")


def _check_backend(args: argparse.Namespace) -> None:
    if args.address and args.backend != "ray":
        raise HexapodError("--address needs --backend ray")


def command_train(args: argparse.Namespace) -> int:
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    from cosim.system import load_system
    from learning.train import train

    _check_backend(args)
    if args.episodes is not None and args.episodes < 1:
        raise HexapodError(f"--episodes must be at least 1, got {args.episodes}")
    if args.workers is not None and not 1 <= args.workers <= 256:
        raise HexapodError(f"--workers must be 1 to 256, got {args.workers}")
    if args.json:
        writable(args.json, "the JSON summary", args.force)
    resume = None
    if args.resume is None:
        with console.status(escape(f"loading {args.scenario} (building FMUs if needed) ...")):
            system = load_system(args.scenario)
            check_learning_section(system)
        if not system.scenario.learning:
            raise ScenarioError(str(system.scenario.path), "learning", "train needs a [learning] section (the "
                                "actions, the episode length, ...): see docs/scenarios.md, \"Learning\", and "
                                "scenarios/learn_*.toml")
        scenario, name = system.scenario, system.scenario.name
    else:
        scenario, name = None, args.resume.parent.name     # the checkpoint's own scenario and workers
        resume = _resume(args)
    out = args.out or Path("runs") / name
    columns = (TextColumn("[bold]episodes"), BarColumn(), MofNCompleteColumn(), TextColumn("{task.fields[last]}"),
               TimeRemainingColumn())
    with Progress(*columns, console=console, transient=False) as bar:
        task = bar.add_task("train", total=args.episodes or 1, last="")

        def show(record: dict, target: int) -> None:
            last = (f"return {record['return']:.1f}, {record.get('forward_velocity_cm_per_s', 0.0):.2f} cm/s"
                    + (f", ended by {record['termination']}" if record.get("termination") else ""))
            bar.update(task, total=target, completed=record["episode"], last=last)

        result = train(scenario, args.episodes, args.workers, out, resume, progress=show,
                       backend=args.backend, address=args.address, force=args.force)
    state = "interrupted: checkpoint" if result.interrupted else "done:"
    console.print(f"{state} {result.final_checkpoint}; training log {out / 'training.mcap'}; "
                  f"{len(result.episodes)} episodes, {result.global_step} steps, {result.updates} updates in "
                  f"{result.wall_s:.0f} s")
    if args.json:
        write_json(args.json, {"out": str(out), "checkpoint": str(result.final_checkpoint),
                               "interrupted": result.interrupted, "episodes": result.episodes,
                               "global_step": result.global_step, "updates": result.updates,
                               "wall_s": result.wall_s}, overwrite=args.force)
    return 130 if result.interrupted else 0


def _resume(args: argparse.Namespace) -> Checkpoint:
    """The checkpoint to continue (read once): its own training goes on, so the command line must name the scenario
    it trained (the same text) and, if given, its worker count; anything else is refused, not ignored."""
    import tomllib

    from cosim.scenario import load_scenario
    from learning.checkpoint import Checkpoint

    checkpoint = Checkpoint.load(args.resume)
    trained = checkpoint.meta["scenario_path"]
    try:
        named = load_scenario(args.scenario).text        # as the training read it (a FIFO refused, CRLF kept)
    except ScenarioError as error:
        raise HexapodError(f"{error}; --resume {args.resume} goes on training {trained}, name that scenario") from None
    if tomllib.loads(named) != tomllib.loads(checkpoint.meta["scenario_text"]):   # the same TOML data: line ends,
        # comments and layout aside
        raise HexapodError(f"{args.scenario} is not the scenario {args.resume} was trained on ({trained}, whose text "
                           "the checkpoint holds); a resumed training goes on with its own scenario: name it, or start "
                           "a new training without --resume")
    if args.episodes is not None and args.episodes < len(checkpoint.episodes):
        raise HexapodError(f"--episodes {args.episodes}: {args.resume} holds {len(checkpoint.episodes)} episodes "
                           "already, and a resumed training goes on from them (its final checkpoint and training "
                           "log would lose the later ones); give more, or evaluate the checkpoint")
    if args.workers is not None and args.workers != checkpoint.workers:
        raise HexapodError(f"--workers {args.workers}: {args.resume} was trained with {checkpoint.workers} worker(s) "
                           "and goes on with them (its exact continuation needs them); leave --workers out")
    return checkpoint


def command_evaluate(args: argparse.Namespace) -> int:
    from cosim.run import MAX_LOG_BYTES, run_summary
    from learning.evaluate import evaluate_checkpoint

    if args.json:
        writable(args.json, "the JSON summary", args.force)
    with console.status(escape(f"evaluating {args.checkpoint} ...")):
        system, result, mean_action, termination = evaluate_checkpoint(
            args.checkpoint, args.scenario, args.out, not args.no_log,
            max_log_bytes=None if args.large_log else MAX_LOG_BYTES)
    table = metrics_table(f"hexapod evaluate {args.checkpoint.name} on {system.scenario.name}", result)
    for name, value in mean_action.items():
        table.add_row(f"mean action {name}", f"{value:.4f}")
    table.add_row("ended by", termination or "(the episode's length)")
    console.print(table)
    if args.json:
        write_json(args.json, {**run_summary(system, result), "mean_action": mean_action,
                               "termination": termination, "checkpoint": str(args.checkpoint)}, overwrite=args.force)
    return 0


def command_sweep(args: argparse.Namespace) -> int:
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    from cosim.files import make_folder
    from cosim.run import stop_on_grid
    from cosim.system import load_system
    from learning.sweep import grid_axes, plot_sweep, sweep

    _check_backend(args)
    if not 1 <= args.workers <= 256:
        raise HexapodError(f"--workers must be 1 to 256, got {args.workers}")
    if args.json:
        writable(args.json, "the JSON report", args.force)
    system = load_system(args.scenario)
    check_learning_section(system)
    axes = grid_axes(system, args.mu, args.phase)
    stop = args.stop_time if args.stop_time is not None else system.scenario.experiment.stop_s
    if stop_on_grid(system.scenario.experiment, stop).n_steps < 2:    # nan, inf and too long raise there
        raise HexapodError(f"--stop-time {stop:g} s is less than two communication steps after the start "
                           f"({system.scenario.experiment.start_s:g} s): a point's settled velocity is over the "
                           "second half of its run")
    with Progress(TextColumn("[bold]sweep"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                  console=console, transient=True) as bar:
        task = bar.add_task("sweep", total=len(axes[0].values) * len(axes[1].values))
        out = args.out or Path("runs") / f"{system.scenario.name}-sweep"
        make_folder(out, "sweep")
        result = sweep(system.scenario, axes, stop, args.workers, lambda n, total: bar.update(task, completed=n),
                       args.backend, args.address, store=out / "points.jsonl")
    for note in result.get("notes", []):
        print_error("[yellow]note:[/]", note)
    plots = plot_sweep(result, out)
    table = Table(title=f"hexapod sweep {system.scenario.name}: forward velocity (cm/s), {stop:g} s runs")
    first, second = axes
    table.add_column(f"{first.input} \\ {second.input}")
    for value in second.values:
        table.add_column(f"{value * second.unit_scale:.4g}{second.unit and ' ' + second.unit}")
    for i, a in enumerate(first.values):
        row = result["points"][i * len(second.values):(i + 1) * len(second.values)]
        table.add_row(f"{a:.4g}", *[f"{p['forward_velocity_cm_per_s']:.2f}" + ("!" if p["fell"] else "") for p in row])
    console.print(table)
    best = result["best"]
    console.print(f"best: {json.dumps(best['action'])} -> {best['forward_velocity_cm_per_s']:.2f} cm/s "
                  f"(settled {best['settled_velocity_cm_per_s']:.2f}); plots: {', '.join(p.name for p in plots)} "
                  f"in {out} (! = fell)")
    if args.json:
        write_json(args.json, result, overwrite=args.force)
    return 0
