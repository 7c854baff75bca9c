"""`hexapod`: the parser of every command group, dispatch, and the one place errors become exit codes."""

from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Callable
from pathlib import Path
from typing import NoReturn

from components.errors import HexapodError
from cosim.interrupts import exit_code, raise_on_sigterm
from cosim.versions import package_version
from hexapod_cli import bench_commands, component_commands, learning_commands, run_commands
from hexapod_cli.output import error_console, print_error

Handler = Callable[[argparse.Namespace], int]
#: The command groups, in the order `hexapod --help` lists them.
GROUPS = (component_commands, run_commands, bench_commands, learning_commands)


#: Options whose value is a range A:B:N that may start with a minus (`--phase -180:90:4`).
RANGE_OPTIONS = ("--mu", "--phase")
_RANGE = re.compile(r"^-[0-9.]")


class Parser(argparse.ArgumentParser):
    """argparse with usage errors on one line and exit code 1, as every other error (argparse uses 2)."""

    def error(self, message: str) -> NoReturn:
        print_error("[red]error:[/]", f"{message} (usage: {' '.join(self.format_usage().split()[1:])})")
        raise SystemExit(1)


def normalise_argv(argv: list[str]) -> tuple[list[str], bool]:
    """(argv with a negative range glued to its option, also to an abbreviation of it, and --debug taken out,
    whether --debug was there); nothing after a `--` is touched."""
    end = argv.index("--") if "--" in argv else len(argv)
    head, tail = argv[:end], argv[end:]
    debug = "--debug" in head
    out: list[str] = []
    for token in head:
        if token == "--debug":
            continue
        option = out[-1] if out else ""
        if len(option) > 3 and any(o.startswith(option) for o in RANGE_OPTIONS) and _RANGE.match(token):
            out[-1] = f"{option}={token}"
        else:
            out.append(token)
    return out + tail, debug


def parser() -> tuple[argparse.ArgumentParser, dict[str, Handler]]:
    """The argument parser and every command's handler by name."""
    root = Parser(
        prog="hexapod",
        description="Hexapod CPG + DDPG locomotion as an FMI 3.0 co-simulation (Ouyang et al. 2021).")
    root.add_argument("--version", action="version", version=f"hexapod {package_version()}")
    root.add_argument("--debug", action="store_true", help="show the traceback of an unexpected error (anywhere "
                                                            "on the command line)")
    commands = root.add_subparsers(dest="command", metavar="COMMAND")
    handlers: dict[str, Handler] = {}
    for group in GROUPS:
        handlers.update(group.add_parsers(commands))
    return root, handlers


def main(argv: list[str] | None = None) -> int:
    try:
        root, handlers = parser()
        argv, debug = normalise_argv(sys.argv[1:] if argv is None else list(argv))
        args = root.parse_args(argv)
    except KeyboardInterrupt:              # Ctrl-C before the command started: nothing to finish
        error_console.print("interrupted")
        return 130
    args.debug = debug
    if args.command is None:
        root.print_help()
        return 1
    raise_on_sigterm()                  # SIGTERM stops a command as Ctrl-C does (logs closed, checkpoints saved)
    try:
        code = handlers[args.command](args)
        return exit_code() if code == 130 else code      # 143 when SIGTERM stopped it
    except HexapodError as error:
        print_error("[red]error:[/]", str(error))
        for note in getattr(error, "__notes__", []):
            print_error("", note)
        return 1
    except KeyboardInterrupt:
        error_console.print("interrupted")
        return exit_code()
    except Exception as error:  # noqa: BLE001 - the last line of defence: one line, never a raw traceback
        if args.debug:
            error_console.print_exception()
        else:
            print_error("[red]internal error:[/]", f"{type(error).__name__}: {error} ({innermost_frame(error)}); "
                        "this is a bug, please report it with the command you ran (add --debug for the traceback)")
        return 1


def innermost_frame(error: BaseException) -> str:
    """file:line of the innermost frame of the error's traceback."""
    tb = error.__traceback__
    while tb is not None and tb.tb_next is not None:
        tb = tb.tb_next
    return f"{Path(tb.tb_frame.f_code.co_filename).name}:{tb.tb_lineno}" if tb else "?"


if __name__ == "__main__":
    sys.exit(main())
