"""`hexapod bench`: every speed figure of the project, each against a baseline measured in the same run.

    hexapod bench [--json PATH] [--quick] [--only GROUP ...]        (also: python -m bench)

Every ours/baseline pair is measured interleaved (ours, baseline, ours, baseline, ...), so a slow
spell of the machine hits both; a figure is the median over the pairs. A figure that is a
difference of two timings (the master's overhead, the logging cost) is reported with its range
over the pairs, and as "below the noise" when that range includes zero, never clamped.

The groups are `GROUPS` below (the help text is made from it); their code is in `cosim_figures.py`,
`physics_figures.py` and `learning_figures.py`.
"""

from __future__ import annotations

import argparse
import datetime
import importlib
import json
import os
import platform
import sys
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from types import ModuleType

from rich.console import Console
from rich.table import Table

from bench.figures import Figure, value_text
from cosim.files import refuse_existing, write_new


@dataclass(frozen=True)
class Settings:
    """How long and how often: --quick is one repetition of shorter runs."""

    quick: bool
    repeats: int
    duration_s: float

    @classmethod
    def of(cls, quick: bool) -> Settings:
        return cls(quick, 1 if quick else 3, 5.0 if quick else 20.0)


@dataclass(frozen=True)
class Group:
    """One benchmark group: a name for --only, what it measures, and how."""

    name: str
    measures: str
    run: Callable[[Settings], list[Figure] | tuple[list[Figure], dict[str, float]]]
    in_quick: bool = True


def _module(name: str) -> ModuleType:
    """A figures module, imported when its group runs (so `hexapod --help` stays light)."""
    return importlib.import_module(f"bench.{name}")


#: Every group, in the order they run and print.
GROUPS: tuple[Group, ...] = (
    Group("co-simulation", "real-time factor of the tripod walk without and with the default logging; the logging "
                           "cost per logged point",
          lambda s: _module("cosim_figures").cosim_figures(s.duration_s, s.repeats)),
    Group("live", "a run served to Foxglove live (--live, no client) against the same run without the server",
          lambda s: _module("cosim_figures").live_figures(s.duration_s, s.repeats)),
    Group("master", "the master's overhead: master steps against the same FMU steps with the inputs replayed",
          lambda s: _module("cosim_figures").overhead_figures(s.repeats)),
    Group("2ms", "the co-simulation at 2 ms physics against the default 1 ms",
          lambda s: _module("cosim_figures").coarse_physics_figure(s.duration_s, s.repeats)),
    Group("defaults", "RFT sand at its converged 0.5 ms sub-step against the flat floor at 1 ms",
          lambda s: _module("cosim_figures").converged_default_figures(s.duration_s, s.repeats)),
    Group("robot", "robot FMU per physics sub-step against bare Pinocchio in C++ (ABA + contact) and the Python "
                   "reference", lambda s: _module("physics_figures").robot_figures(s.repeats)),
    Group("mujoco", "MuJoCo on the same robot, driven by the same references: steps per second and forward "
                    "velocity (elliptic and pyramidal cones)",
          lambda s: _module("physics_figures").mujoco_figures(max(s.duration_s, 6.0), s.repeats)),
    Group("reset", "episode reset: restoring a saved system state against Master.reset() and re-instantiating",
          lambda s: _module("cosim_figures").reset_figures(s.repeats)),
    Group("training", "DDPG in the loop: environment steps per second with 1 and 2 workers, the learner's cost per "
                      "update, the paper's schedule projected",
          lambda s: _module("learning_figures").training_figures(s.repeats, s.quick)),
    Group("ray", "the Ray backend against local processes: sweep points and training steps per second",
          lambda s: _module("learning_figures").ray_figures(s.quick)),
    Group("long-run", "a 3600 s run against 60 s ones (not in --quick)",
          lambda s: _module("cosim_figures").long_run_figures(), in_quick=False),
)


def groups_help() -> str:
    """The groups as the help text lists them."""
    return "\n".join(f"  {g.name}: {g.measures}" for g in GROUPS)


def run_all(quick: bool = False, progress: Callable[[str], None] | None = None,
            only: tuple[str, ...] = ()) -> dict:
    """Every group (or those named in `only`); the report as `--json` writes it."""
    settings = Settings.of(quick)
    unknown = sorted(set(only) - {g.name for g in GROUPS})
    if unknown:
        raise ValueError(f"unknown benchmark group(s) {', '.join(unknown)}; known: {', '.join(g.name for g in GROUPS)}")
    chosen = [g for g in GROUPS if (g.name in only if only else g.in_quick or not quick)]
    figures: list[Figure] = []
    extra: dict[str, float] = {}
    load_before = os.getloadavg()[0]         # what else ran: the 1-minute load average around the run
    for group in chosen:
        if progress:
            progress(group.name)
        result = group.run(settings)
        if isinstance(result, tuple):
            result, more = result
            extra.update(more)
        figures.extend(result)
    return {"date": datetime.date.today().isoformat(), "machine": f"{platform.machine()}, {_cpus()} cores",
            "cpus": _cpus(), "load_average": {"before": load_before, "after": os.getloadavg()[0]},
            "python": platform.python_version(), "quick": quick, "groups": [g.name for g in chosen],
            "figures": [{**asdict(f), "ratio": f.ratio, "met": f.met, "below_noise": f.below_noise}
                        for f in figures], **extra}


def _cpus() -> int:
    return os.cpu_count() or 0


def print_report(report: dict, console: Console) -> None:
    table = Table(title=f"hexapod bench ({report['date']}, {report['machine']}; medians of interleaved pairs)")
    for column in ("figure", "ours", "baseline", "ratio", "target", "met"):
        table.add_column(column)
    for f in report["figures"]:
        met = "below noise" if f["below_noise"] else {True: "[green]yes[/]", False: "[red]no[/]", None: ""}[f["met"]]
        table.add_row(f["name"], value_text(f), f"{f['baseline']:.4g} ({f['baseline_name']})", f"{f['ratio']:.3g}",
                      f["target"], met)
    console.print(table)


def parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="hexapod bench", description=__doc__.splitlines()[0],
                                     epilog="groups:\n" + groups_help(), formatter_class=argparse.RawTextHelpFormatter)
    add_arguments(parser)
    return parser


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """--json, --quick and --only (also `hexapod bench`'s)."""
    parser.add_argument("--json", type=Path, metavar="PATH", help="also write the figures as JSON")
    parser.add_argument("--force", action="store_true", help="overwrite an existing --json file")
    parser.add_argument("--quick", action="store_true", help="one repetition of shorter runs (for tests)")
    parser.add_argument("--only", nargs="+", metavar="GROUP", choices=[g.name for g in GROUPS], default=(),
                        help="run only these groups (names below)")


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    if args.json:
        refuse_existing(args.json, "the benchmark report", args.force)
    return run(args.quick, tuple(args.only), args.json, args.force)


def run(quick: bool, only: tuple[str, ...], json_path: Path | None, overwrite: bool = False) -> int:
    console = Console(width=None if sys.stdout.isatty() else 160)
    with console.status("benchmarking ...") as status:
        report = run_all(quick, progress=lambda label: status.update(f"benchmarking: {label} ..."), only=only)
    print_report(report, console)
    if json_path:
        json_path.parent.mkdir(parents=True, exist_ok=True)
        write_new(json_path, json.dumps(report, indent=2).encode(), "the benchmark report", overwrite)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
