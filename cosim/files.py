"""Output files that are never overwritten by accident and never left half-written.

A result is written beside its destination first, then placed: atomically, replacing a symlink at the
destination rather than writing through it to its target, and over an existing file only when asked.
"""

from __future__ import annotations

import contextlib
import errno
import os
import shutil
from pathlib import Path

from components.errors import HexapodError


def _discard(partial: Path) -> None:
    with contextlib.suppress(OSError):        # not there, or its folder is not one
        partial.unlink()


def partial_path(out: Path) -> Path:
    """Where `out` is written before it is placed (same folder: the move is a rename)."""
    return out.with_name(f".{out.name}.partial-{os.getpid()}")


def exists(out: Path) -> bool:
    """A file, a folder or a symlink (also a dangling one) is at `out`."""
    return out.exists() or out.is_symlink()


def refuse_existing(out: Path, what: str, overwrite: bool) -> None:
    """HexapodError if `out` is taken and `overwrite` is off (checked before the work, and again when placing)."""
    if not overwrite and exists(out):
        raise HexapodError(f"{out}: exists already; {what} is never overwritten (add --force to replace it)")


def place(partial: Path, out: Path, what: str, overwrite: bool) -> None:
    """Move the finished `partial` to `out` (see the module docstring); `partial` is gone afterwards either way."""
    try:
        if overwrite:
            os.replace(partial, out)
            return
        try:
            os.link(partial, out)                # fails if anything is at `out`, a dangling symlink included
        except OSError as error:
            if error.errno not in (errno.EPERM, errno.ENOTSUP, errno.EOPNOTSUPP):
                raise
            with partial.open("rb") as source, out.open("xb") as target:     # a file system without hard links
                shutil.copyfileobj(source, target)
        partial.unlink()
    except FileExistsError:
        _discard(partial)
        raise HexapodError(f"{out}: exists already; {what} is never overwritten (add --force to replace it)") from None
    except OSError as error:
        _discard(partial)
        raise HexapodError(f"{out}: {what} cannot be written ({error.strerror})") from None


def write_new(out: Path, data: bytes, what: str, overwrite: bool = False) -> None:
    """Write `data` to `out` by way of a partial file (module docstring)."""
    partial = partial_path(out)
    try:
        partial.write_bytes(data)
    except OSError as error:
        _discard(partial)
        raise HexapodError(f"{out}: {what} cannot be written ({error.strerror})") from None
    place(partial, out, what, overwrite)
