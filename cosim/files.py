"""Output files that are never overwritten by accident and never left half-written.

A result is written beside its destination first, then placed: atomically, replacing a symlink at the
destination rather than writing through it to its target, and over an existing file only when asked.
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import os
import shutil
from pathlib import Path

from components.errors import HexapodError


def _discard(partial: Path) -> None:
    with contextlib.suppress(OSError):        # not there, or its folder is not one
        partial.unlink()


def partial_path(out: Path) -> Path:
    """Where `out` is written before it is placed: the same folder (the move is a rename), a short name of its own
    (a name that fits `out`'s folder must not fail here for its length)."""
    digest = hashlib.sha256(out.name.encode()).hexdigest()[:12]
    return out.with_name(f".hexapod-{os.getpid()}-{digest}.partial")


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


def make_folder(out_dir: Path, what: str) -> Path:
    """`out_dir`, made with its parents if needed; a HexapodError naming the OS's reason if it cannot be."""
    if out_dir.exists() and not out_dir.is_dir():
        raise HexapodError(f"{out_dir}: the {what}'s output folder is an existing file (give --out a folder)")
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise HexapodError(f"{out_dir}: the {what}'s output folder cannot be made ({error.strerror})") from None
    return out_dir
