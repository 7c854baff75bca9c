"""`hexapod`: the parser of every command group, dispatch, and the one place errors become exit codes."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

from rich.markup import escape

from components.errors import HexapodError
from cosim.interrupts import exit_code, raise_on_sigterm
from cosim.versions import package_version
from hexapod_cli import bench_commands, component_commands, learning_commands, run_commands
from hexapod_cli.output import error_console

Handler = Callable[[argparse.Namespace], int]
#: The command groups, in the order `hexapod --help` lists them.
GROUPS = (component_commands, run_commands, bench_commands, learning_commands)


def parser() -> tuple[argparse.ArgumentParser, dict[str, Handler]]:
    """The argument parser and every command's handler by name."""
    root = argparse.ArgumentParser(
        prog="hexapod",
        description="Hexapod CPG + DDPG locomotion as an FMI 3.0 co-simulation (Ouyang et al. 2021).")
    root.add_argument("--version", action="version", version=f"hexapod {package_version()}")
    root.add_argument("--debug", action="store_true", help="show the traceback of an unexpected error")
    commands = root.add_subparsers(dest="command", metavar="COMMAND")
    handlers: dict[str, Handler] = {}
    for group in GROUPS:
        handlers.update(group.add_parsers(commands))
    return root, handlers


def main(argv: list[str] | None = None) -> int:
    root, handlers = parser()
    args = root.parse_args(argv)
    if args.command is None:
        root.print_help()
        return 2
    raise_on_sigterm()                  # SIGTERM stops a command as Ctrl-C does (logs closed, checkpoints saved)
    try:
        code = handlers[args.command](args)
        return exit_code() if code == 130 else code      # 143 when SIGTERM stopped it
    except HexapodError as error:
        error_console.print(f"[red]error:[/] {escape(str(error))}")
        for note in getattr(error, "__notes__", []):
            error_console.print(escape(note))
        return 1
    except KeyboardInterrupt:
        error_console.print("interrupted")
        return exit_code()
    except Exception as error:  # noqa: BLE001 - the last line of defence: one line, never a raw traceback
        if args.debug:
            error_console.print_exception()
        else:
            error_console.print(f"[red]internal error:[/] {type(error).__name__}: {escape(str(error))} "
                                f"({innermost_frame(error)}); this is a bug, please report it with the command you "
                                "ran (add --debug for the traceback)")
        return 1


def innermost_frame(error: BaseException) -> str:
    """file:line of the innermost frame of the error's traceback."""
    tb = error.__traceback__
    while tb is not None and tb.tb_next is not None:
        tb = tb.tb_next
    return f"{Path(tb.tb_frame.f_code.co_filename).name}:{tb.tb_lineno}" if tb else "?"


if __name__ == "__main__":
    sys.exit(main())
