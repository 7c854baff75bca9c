"""What every command shares: the consoles, checked output paths, JSON files, the run summary and its table."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from rich.console import Console
from rich.markup import escape
from rich.table import Table

from components.errors import HexapodError
from cosim.files import refuse_existing, write_new

if TYPE_CHECKING:
    from cosim.run import RunResult
    from cosim.system import System

# Wide enough for the verify table when the output is a file or a pipe (rich defaults to 80 there). No emoji
# codes and no markup: a range such as 0:90:4, a path with [brackets] or a user's name prints as typed.
console = Console(width=None if sys.stdout.isatty() else 160, emoji=False, markup=False, soft_wrap=True)
error_console = Console(stderr=True, width=None if sys.stderr.isatty() else 160, emoji=False, highlight=False)


def print_error(label: str, message: str) -> None:
    """One line on stderr whatever the terminal: `label` (markup) then `message` (plain text, never wrapped)."""
    one_line = "; ".join(part.strip() for part in str(message).splitlines() if part.strip())
    error_console.print(f"{label} {escape(one_line)}" if label else escape(one_line), soft_wrap=True)


def print_warning(message: str) -> None:
    print_error("[yellow]warning:[/]", message)


def writable(path: Path, what: str, overwrite: bool = False) -> Path:
    """`path` if a file can be written there (checked before the work that produces it), else HexapodError; an
    existing file only with `overwrite` (--force)."""
    if path.is_dir():
        raise HexapodError(f"{path}: is a directory; {what} needs a file name")
    refuse_existing(path, what, overwrite)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise HexapodError(f"{path}: {what} cannot be written there ({error.strerror})") from None
    if not os.access(path.parent, os.W_OK):
        raise HexapodError(f"{path}: {what} cannot be written there (permission denied)")
    return path


def write_json(path: Path, data: object, what: str = "the JSON summary", overwrite: bool = False) -> None:
    """Write `data` as JSON by way of a partial file: never through a symlink, never half-written, an existing
    file only with `overwrite`."""
    text = json.dumps(data, indent=2, default=str).encode()
    write_new(writable(path, what, overwrite), text, what, overwrite)


def metrics_table(title: str, result: RunResult) -> Table:
    """The summary table of a run: every instance's metrics, the timing, the log."""
    table = Table(title=title)
    table.add_column("metric")
    table.add_column("value")
    for instance, metrics in result.metrics.items():
        for label, value in metrics.rows():
            table.add_row(label if len(result.metrics) == 1 else f"{instance}: {label}", value)
    table.add_row("simulated / wall time", f"{result.simulated_s:.2f} s / {result.wall_s:.2f} s "
                                           f"(real-time factor {result.real_time_factor:.1f}; "
                                           f"setup {result.setup_s * 1000:.0f} ms)")
    table.add_row("log", str(result.log_path) if result.log_path else "(not logged)")
    return table


def check_learning_section(system: System) -> None:
    """A scenario's [learning] table is checked whatever the command (a typo there is a mistake too)."""
    if system.scenario.learning:
        from learning.config import check_action_inputs, parse_learning

        check_action_inputs(parse_learning(system.scenario), system)
