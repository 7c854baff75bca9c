"""`hexapod run`, `analyze` and `export-ssp`: scenarios through the master, logs back through the reader."""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from pathlib import Path

from rich.markup import escape
from rich.table import Table

from components.errors import HexapodError
from hexapod_cli.output import (
    check_learning_section,
    console,
    error_console,
    metrics_table,
    print_error,
    print_warning,
    writable,
    write_json,
)


def add_parsers(commands: argparse._SubParsersAction) -> dict[str, Callable[[argparse.Namespace], int]]:
    run = commands.add_parser("run", help="run a scenario file or a bare FMU (progress, summary table, MCAP log)",
                              description="Run a scenario: co-simulate its FMUs, log to MCAP, print a summary. "
                                          "A bare FMU (MODEL.fmu) runs alone with its default experiment, as "
                                          "`fmpy simulate` runs it, every output logged; an SSP 1.0 system "
                                          "(SYSTEM.ssp, an unpacked SSP folder or an .ssd) runs as the scenario "
                                          "its SystemStructure.ssd describes.")
    run.add_argument("scenario", type=Path, help="scenario file (scenarios/*.toml), an FMI 3.0 FMU (MODEL.fmu) or "
                                                      "an SSP 1.0 system (SYSTEM.ssp)")
    run.add_argument("--stop-time", type=float, metavar="S", help="stop here instead of the scenario's stop time")
    run.add_argument("--step", type=float, metavar="H", help="communication step instead of the scenario's or "
                                                             "the FMU's default")
    run.add_argument("--no-validate", action="store_true", help="a bare FMU or an SSP: run it without checking "
                                                                "its model descriptions (and SSD, SSV files) "
                                                                "against the FMI 3.0 (SSP 1.0) schemas")
    run.add_argument("--out", type=Path, metavar="LOG", help="log file (default logs/<scenario>-<time>.mcap)")
    run.add_argument("--json", type=Path, metavar="SUMMARY", help="also write the summary as JSON")
    run.add_argument("--force", action="store_true", help="overwrite an existing --json file")
    run.add_argument("--large-log", action="store_true", help="log even when the log is expected to pass 10 GB "
                                                              "(the size is estimated before the first step)")
    run.add_argument("--no-log", action="store_true", help="do not write a log")
    run.add_argument("--live", action="store_true", help="serve the run to Foxglove as it goes (WebSocket, the "
                                                         "log's topics; docs/foxglove.md)")
    run.add_argument("--port", type=int, default=8765, metavar="P", help="the --live server's port on localhost "
                                                                         "(default 8765, Foxglove's; 0: any free)")

    analyze = commands.add_parser("analyze", help="metrics and plots of one or more run logs",
                                  description="Read MCAP logs: metrics table (a comparison for several logs) "
                                              "and PNG plots.")
    analyze.add_argument("logs", type=Path, nargs="+", metavar="LOG", help="MCAP log(s) written by hexapod run")
    analyze.add_argument("--out", type=Path, metavar="DIR", help="plot directory (default <first log>-analysis)")
    analyze.add_argument("--json", action="store_true", help="print the metrics as JSON instead of a table")

    export = commands.add_parser("export-ssp", help="write a scenario as an SSP 1.0 archive",
                                 description="Write SystemStructure.ssd and the FMUs (scalar interface) as an "
                                             "SSP 1.0 archive that other importers (e.g. ecos) can run.")
    export.add_argument("scenario", type=Path, help="scenario file")
    export.add_argument("out", type=Path, metavar="OUT.ssp", help="archive to write")
    export.add_argument("--force", action="store_true", help="overwrite an existing archive")
    return {"run": command_run, "analyze": command_analyze, "export-ssp": command_export_ssp}


def command_run(args: argparse.Namespace) -> int:
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    from cosim.run import MAX_LOG_BYTES, Interrupted, run_scenario, run_summary, stop_on_grid

    if args.json:
        writable(args.json, "the JSON summary", args.force)         # before the run, not after it
    with console.status(escape(f"loading {args.scenario} (building FMUs if needed) ...")):
        system = _system_to_run(args.scenario, args.step, args.stop_time, not args.no_validate)
    check_learning_section(system)
    for warning in system.warnings:
        print_warning(warning)
    experiment = system.scenario.experiment
    stop = stop_on_grid(experiment, args.stop_time)
    if stop.moved:
        print_error("[yellow]note:[/]", f"stop time {stop.requested_s:g} s is off the {experiment.step_s:g} s "
                            f"communication grid; the run stops at {stop.stop_s:.10g} s")
    columns = (TextColumn("[bold]{task.description}"), BarColumn(), TextColumn("{task.fields[t]:.2f} / {task.total} s"),
               TimeRemainingColumn())
    with _live_view(system, args) as live, Progress(*columns, console=console, transient=True) as bar:
        task = bar.add_task(system.scenario.name, total=stop.stop_s - experiment.start_s, t=0.0)
        try:
            result = run_scenario(system, stop.stop_s, args.out, not args.no_log,
                                  progress=lambda t: bar.update(task, completed=t - experiment.start_s, t=t),
                                  max_log_bytes=None if args.large_log else MAX_LOG_BYTES, on_log_size=_log_size,
                                  live=live)
        except Interrupted as interrupt:
            bar.stop()
            where = f"; log closed: {interrupt.log_path}" if interrupt.log_path else ""
            error_console.print(f"interrupted at t = {interrupt.time_s:.3f} s{where}")
            return 130
    console.print(metrics_table(f"hexapod run {system.scenario.name}", result))
    if args.json:
        write_json(args.json, run_summary(system, result), overwrite=args.force)
    return 0


def _system_to_run(path: Path, step_s: float | None, stop_s: float | None, validate: bool):  # noqa: ANN202
    """The system (cosim.system.System) of a scenario file, or of a bare FMU (`MODEL.fmu`) with its default
    experiment, `stop_s` its stop; `step_s` overrides the communication step."""
    from cosim.bare_fmu import scenario_for_fmu
    from cosim.scenario import load_scenario, scenario_variant
    from cosim.system import resolve

    if path.suffix.lower() == ".fmu":
        return resolve(scenario_for_fmu(path, step_s, stop_s, validate))
    if path.suffix.lower() in (".ssp", ".ssd") or (path / "SystemStructure.ssd").is_file():
        from cosim.ssp_import import system_for_ssp

        return system_for_ssp(path, step_s, stop_s, validate)
    if not validate:
        raise HexapodError("--no-validate is for a bare FMU or an SSP; in a scenario set validate = false on the "
                           "component")
    scenario = load_scenario(path)
    return resolve(scenario_variant(scenario, {"experiment.step": step_s}) if step_s is not None else scenario)


def _live_view(system, args: argparse.Namespace):  # noqa: ANN001, ANN202 - a System; a context manager
    """The --live server (closed on every way out), or a null context."""
    import contextlib

    if not args.live:
        return contextlib.nullcontext()
    if not 0 <= args.port <= 65535:
        raise HexapodError(f"--port {args.port}: a port is 0 to 65535")
    from cosim.live import LiveView

    live = LiveView(system, port=args.port)
    error_console.print(f"live view: {live.url} (in Foxglove: Open connection, Foxglove WebSocket)")
    return live


#: From this expected size on, `hexapod run` says how large its log will be before it starts.
NOTE_LOG_BYTES = 100e6


def _log_size(expected: float) -> None:
    from cosim.run import size_text

    if expected >= NOTE_LOG_BYTES:
        print_error("[yellow]note:[/]", f"the log will be about {size_text(expected)}")


def command_analyze(args: argparse.Namespace) -> int:
    from cosim.files import make_folder
    from cosim.log_reader import read_log
    from cosim.metrics import log_metrics
    from cosim.plots import plot_all

    if any(_is_training_log(path) for path in args.logs):
        return _analyze_training(args)
    logs = [read_log(path) for path in args.logs]
    for log in logs:
        for warning in log.warnings():
            print_warning(warning)
    metrics = []
    for log in logs:
        found, warnings = log_metrics(log)
        for warning in warnings:
            print_warning(warning)
        metrics.append(found)
    out = args.out or args.logs[0].with_name(args.logs[0].stem + "-analysis")
    plot_warnings: list[str] = []
    plots = plot_all(logs, make_folder(out, "analysis"), plot_warnings)
    for warning in plot_warnings:
        print_warning(warning)
    if not plots and not any(metrics):
        raise HexapodError(f"{args.logs[0]}: nothing to analyze (no channels of a known component or FMU outputs)")
    if args.json:
        print(json.dumps({"logs": [{"path": str(log.path), "scenario": log.scenario_name, "truncated": log.truncated,
                                    "damage": log.damage,
                                    "metrics": next(iter(m.values())).as_dict() if m else None,
                                    "components": {name: r.as_dict() for name, r in m.items()}}
                                   for log, m in zip(logs, metrics, strict=True)],
                          "plots": [str(p) for p in plots]}, indent=2, default=str))
        return 0
    columns = sorted({(instance, tuple(label for label, _ in r.rows())) for m in metrics for instance, r in m.items()})
    for instance, labels in columns:
        table = Table(title=f"hexapod analyze: {instance}")
        table.add_column("metric")
        for log in logs:
            table.add_column(f"{log.scenario_name}\n{log.path.name}")
        for i, label in enumerate(labels):
            table.add_row(label, *[m[instance].rows()[i][1] if instance in m else "-" for m in metrics])
        console.print(table)
    console.print(f"plots: {', '.join(p.name for p in plots)} in {out}")
    return 0


def _is_training_log(path: Path) -> bool:
    """Whether the file is a log of `hexapod train`: its metadata record, read before the first chunk."""
    from learning.training_log import is_training_log

    return is_training_log(path)


def _analyze_training(args: argparse.Namespace) -> int:
    """The learning curve of a training log (one log at a time)."""
    from cosim.files import make_folder
    from learning.plots import plot_learning_curve
    from learning.training_log import read_training_log

    if len(args.logs) != 1:
        raise HexapodError("hexapod analyze takes one training log at a time")
    log = read_training_log(args.logs[0])
    for warning in log.warnings:
        print_warning(warning)
    metadata, episodes = log.metadata, log.episodes
    if not episodes:
        raise HexapodError(f"{args.logs[0]}: a training log without episodes")
    out = make_folder(args.out or args.logs[0].with_name(args.logs[0].stem + "-analysis"), "analysis")
    plot = plot_learning_curve(episodes, out, f"{Path(metadata.get('scenario_path', '')).stem}: learning curve")
    returns = [e["return"] for e in episodes]
    if args.json:
        print(json.dumps({"log": str(args.logs[0]), "episodes": len(episodes), "last_return": returns[-1],
                          "best_return": max(returns), "plots": [str(plot)],
                          "warnings": log.warnings}, indent=2))
        return 0
    console.print(f"{len(episodes)} episodes: return {returns[0]:.1f} (first) .. {returns[-1]:.1f} (last), best "
                  f"{max(returns):.1f}; plot: {plot}")
    return 0


def command_export_ssp(args: argparse.Namespace) -> int:
    from cosim.ssp import export_ssp
    from cosim.system import load_system

    writable(args.out, "the SSP archive", args.force)
    with console.status(escape(f"exporting {args.scenario} (building scalar-interface FMUs if needed) ...")):
        system = load_system(args.scenario)
        out = export_ssp(system, args.out, overwrite=args.force)
    console.print(f"{system.scenario.name}: SSP written to {out}")
    return 0
