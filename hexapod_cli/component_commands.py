"""`hexapod build` and `hexapod verify`: the FMUs of the component registry and their checks."""

from __future__ import annotations

import argparse
import platform
import time
from collections.abc import Callable
from pathlib import Path

from rich.markup import escape
from rich.table import Table
from rich.text import Text

from components.errors import HexapodError
from cosim.versions import package_version
from hexapod_cli.output import console, write_json


def add_parsers(commands: argparse._SubParsersAction) -> dict[str, Callable[[argparse.Namespace], int]]:
    build = commands.add_parser("build", help="build the FMUs (cached: rebuilt only when sources change)",
                                description="Build fmus/<component>.fmu for each component.")
    build.add_argument("components", nargs="*", metavar="COMPONENT", help="components to build (default: all)")
    build.add_argument("--force", action="store_true", help="rebuild even if the cache is up to date")

    verify = commands.add_parser("verify", help="check the model equations (table; non-zero exit on failure)",
                                 description="Verify the paper's equations against CasADi, the FMUs and "
                                             "physical invariants. Prints a table; exits 1 if a check fails.")
    verify.add_argument("target", nargs="?", default="all", help="a component of the registry, or all (default)")
    verify.add_argument("--json", type=Path, metavar="PATH", help="also write the results as JSON")
    verify.add_argument("--force", action="store_true", help="overwrite an existing --json file")
    verify.add_argument("--basin-samples", type=int, default=40, metavar="N",
                        help="random initial states per gait and topology for the basin check (default 40)")
    return {"build": command_build, "verify": command_verify}


def component_names(requested: list[str]) -> list[str]:
    """The requested registry names (all of them for none), or HexapodError naming the unknown ones."""
    from components.registry import COMPONENTS

    unknown = [n for n in requested if n not in COMPONENTS]
    if unknown:
        raise HexapodError(f"unknown component(s) {', '.join(unknown)}; known: {', '.join(COMPONENTS)}")
    return requested or list(COMPONENTS)


def command_build(args: argparse.Namespace) -> int:
    from components.registry import component

    for name in component_names(args.components):
        started = time.perf_counter()
        with console.status(escape(f"building {name} ...")):
            result = component(name).build(force=args.force)
        state = "built" if result.rebuilt else "up to date"
        console.print(f"{name}: {state} -> {result.path} ({time.perf_counter() - started:.1f} s)")
    return 0


def command_verify(args: argparse.Namespace) -> int:
    from components.registry import component
    from components.verification import verdict

    names = component_names([] if args.target == "all" else [args.target])
    if args.basin_samples < 1:
        raise HexapodError(f"--basin-samples must be at least 1, got {args.basin_samples}")
    report = {"hexapod_version": package_version(), "python": platform.python_version(),
              "packages": {name: package_version(name) for name in ("casadi", "fmpy", "numpy", "pin")},
              "components": {}}
    all_passed = True
    for name in names:
        comp = component(name)
        with console.status(escape(f"{name}: building ...")) as status:
            fmu_path = comp.build().path
            # the FMUs of other components its checks drive (the robot walks under the CPG)
            partners = {other: component(other).build().path for other in comp.verify_with}
            checks = comp.verify(fmu_path, basin_samples=args.basin_samples, fmus=partners,
                                 progress=lambda label, n=name: status.update(f"{n}: {label} ..."))
        console.print(_checks_table(name, checks))
        n_passed, failed, informational = verdict(checks)
        passed = failed == 0
        all_passed &= passed
        console.print(f"{name}: {n_passed} passed, {failed} failed, {informational} reported as information")
        report["components"][name] = {"passed": passed, "checks": [c.as_dict() for c in checks]}
    report["passed"] = all_passed
    if args.json:
        write_json(args.json, report, "the verification report", overwrite=args.force)
        console.print(f"results written to {args.json}")
    return 0 if all_passed else 1


def _checks_table(name: str, checks: list) -> Table:
    table = Table(title=f"hexapod verify {name}", show_lines=False)
    for column in ("check", "value", "tolerance", "source", "pass"):
        table.add_column(column, overflow="fold")
    for check in checks:
        mark = (Text("info", style="blue") if check.informational else Text("pass", style="green") if check.passed
                else Text("FAIL", style="bold red"))
        table.add_row(check.name, check.value, check.tolerance, check.source, mark)
    return table
