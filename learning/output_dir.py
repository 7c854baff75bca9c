"""One writer per output folder: a lock held while a training or a sweep writes there, and a fresh training's
refusal to mix its files with another's."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from pathlib import Path

from filelock import FileLock, Timeout

from components.errors import HexapodError
from cosim.files import make_folder

#: The lock file in an output folder (left there; it is held only while its writer runs).
LOCK_NAME = ".hexapod.lock"


class OutputInUseError(HexapodError):
    """Another training or sweep is writing into the folder."""


@contextlib.contextmanager
def exclusive(out_dir: Path, what: str) -> Iterator[Path]:
    """Hold `out_dir`'s lock for the block (created with the folder if needed); OutputInUseError if another
    process holds it. `what` names the writer in the message ("training", "sweep")."""
    make_folder(out_dir, what)
    lock = FileLock(out_dir / LOCK_NAME)
    try:
        lock.acquire(timeout=0)
    except Timeout:
        raise OutputInUseError(f"{out_dir}: another training or sweep is writing there (it holds "
                               f"{out_dir / LOCK_NAME}); wait for it, or give this {what} another --out") from None
    except OSError as error:
        raise HexapodError(f"{out_dir / LOCK_NAME}: the {what}'s lock cannot be taken ({error.strerror})") from None
    try:
        yield out_dir
    finally:
        lock.release()


def require_fresh(out_dir: Path) -> None:
    """HexapodError if `out_dir` already holds files (of another training): a new training does not mix its
    log and checkpoints with theirs."""
    if not out_dir.is_dir():
        return
    found = sorted(p.name for p in out_dir.iterdir() if not p.name.startswith(LOCK_NAME))
    if found:
        shown = ", ".join(found[:3]) + (", ..." if len(found) > 3 else "")
        raise HexapodError(f"{out_dir}: not empty ({shown}); a new training would mix its files with those: give "
                           "another --out, --resume a checkpoint from there, or --force to write there anyway")
