"""`hexapod bench`: the speed figures of bench/ (each against a baseline measured in the same run)."""

from __future__ import annotations

import argparse
import importlib.util
from collections.abc import Callable

from bench import suite
from components.errors import HexapodError
from hexapod_cli.output import writable


def add_parsers(commands: argparse._SubParsersAction) -> dict[str, Callable[[argparse.Namespace], int]]:
    bench = commands.add_parser("bench", help="speed figures against same-run baselines (MuJoCo, bare C++)",
                                description="Benchmarks, each figure against a baseline measured in the same run "
                                            "(medians of interleaved pairs).",
                                epilog="groups:\n" + suite.groups_help(), formatter_class=argparse.RawTextHelpFormatter)
    suite.add_arguments(bench)
    return {"bench": command_bench}


def command_bench(args: argparse.Namespace) -> int:
    if importlib.util.find_spec("mujoco") is None:
        raise HexapodError("hexapod bench needs the bench extra (MuJoCo, the same-robot baseline): "
                           "pip install -e \".[bench]\"")
    if args.json:
        writable(args.json, "the benchmark report", args.force)     # before minutes of benchmarks, not after them
    return suite.run(args.quick, tuple(args.only), args.json, args.force)
