"""Ctrl-C and SIGTERM: held back during short critical sections (opening and finishing a log), or recorded and
acted on at a safe point (between two communication steps, between two training rounds).

SIGTERM is Ctrl-C with another exit code: the command line turns it into KeyboardInterrupt
(`raise_on_sigterm`), so every path that finishes a log or saves a checkpoint on Ctrl-C does so on SIGTERM,
and `exit_code()` says 143 instead of 130."""

from __future__ import annotations

import contextlib
import os
import signal
import threading
from collections.abc import Iterator
from types import FrameType


@contextlib.contextmanager
def deferred_interrupts() -> Iterator[None]:
    """Inside the block, SIGINT is recorded instead of raised; KeyboardInterrupt follows on leaving it.

    Only the main thread can install signal handlers; elsewhere (and in a worker process that leaves its signals
    to its parent) the block runs unprotected."""
    if not _handles_signals():
        yield
        return
    received: list[int] = []

    def hold(signum: int, frame: FrameType | None) -> None:
        received.append(signum)

    previous = {signum: signal.signal(signum, hold) for signum in STOP_SIGNALS}
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
    if received:
        if _active:                 # inside a StopRequests block: it acts on the signal at its safe point
            _active[0]._record(received[0], None)
            return
        _note(received[0])
        raise KeyboardInterrupt


#: The signals that stop a run, a sweep or a training as Ctrl-C does.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
_received: list[int] = []
#: The StopRequests blocks entered, outermost first: only the outermost records (a run inside a training's round
#: finishes, and the training stops after the round).
_active: list[StopRequests] = []
#: The process whose stop signals this module handles: the one that imported it (a forked child inherits this
#: value and so handles none) unless it called `leave_signals_to_parent`.
_owner_pid: int | None = os.getpid()


def _handles_signals() -> bool:
    return os.getpid() == _owner_pid and threading.current_thread() is threading.main_thread()


#: The signals that stop a command.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


@contextlib.contextmanager
def children_start_deaf() -> Iterator[None]:
    """Block Ctrl-C and SIGTERM in this thread while worker processes start. A forked child keeps the parent's
    handlers until it sets its own (`leave_signals_to_parent`), and a signal in between raised the parent's
    KeyboardInterrupt in the child outside multiprocessing's bootstrap, so the child ran on as a copy of the
    parent (seen on CI: a forked sweep worker went on with the test session). The children inherit the block
    and lift it once their own handlers are set; here the block ends with the block, and a signal that came
    meanwhile is delivered then."""
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def leave_signals_to_parent(ignore_sigterm: bool = False) -> None:
    """In a worker process (a sweep point, a rollout worker): Ctrl-C ignored (the parent decides), SIGTERM (how a
    pool stops its workers) exits at once through every `with` and `finally`, so unpacked FMUs are removed, or is
    ignored too (`ignore_sigterm`: the parent stops the worker by other means); no block of this module records
    either. Then the signals blocked by `children_start_deaf` are let through, to these handlers."""
    global _owner_pid
    _owner_pid = None

    def leave(signum: int, frame: FrameType | None) -> None:
        raise SystemExit(128 + signum)

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN if ignore_sigterm else leave)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)


def _note(signum: int) -> None:
    """Remember the first stop signal of this process (for its exit code)."""
    if not _received:
        _received.append(signum)


def raise_on_sigterm() -> None:
    """From now on SIGTERM raises KeyboardInterrupt as Ctrl-C does (main thread; the command line calls it)."""
    _received.clear()

    def stop(signum: int, frame: FrameType | None) -> None:
        _note(signum)
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, stop)


def exit_code() -> int:
    """The exit code of a stopped command: 128 + the signal that stopped it (130 Ctrl-C, 143 SIGTERM)."""
    return 128 + (_received[0] if _received else signal.SIGINT)


class StopRequests:
    """Within the block, SIGINT and SIGTERM are recorded instead of raised: `received` is the first one (or
    None), for the caller to act on at a safe point. Inside another such block it records nothing (the outer
    one acts). Only the main thread can install handlers; elsewhere the signals act as before."""

    def __init__(self) -> None:
        self.received: int | None = None
        self._previous: dict[int, object] = {}

    def __enter__(self) -> StopRequests:
        if _handles_signals():
            if not _active:
                self._previous = {signum: signal.signal(signum, self._record) for signum in STOP_SIGNALS}
            _active.append(self)
        return self

    def _record(self, signum: int, frame: FrameType | None) -> None:
        if self.received is None:
            self.received = signum
            _note(signum)

    def __exit__(self, *exc: object) -> None:
        if self in _active:
            _active.remove(self)
        if self._previous and _active:          # left before a block it enclosed: hand the handlers to that one
            _active[0]._previous, self._previous = self._previous, {}
            for signum in STOP_SIGNALS:
                signal.signal(signum, _active[0]._record)
            return
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)
        self._previous = {}
