"""Ctrl-C and SIGTERM (cosim/interrupts.py): recorded for a safe point inside StopRequests, only by the outermost
block, forwarded to it from a deferred section, and raised as KeyboardInterrupt elsewhere."""

from __future__ import annotations

import os
import signal

import pytest

from cosim import interrupts


@pytest.fixture(autouse=True)
def _restore_handlers():
    saved = {s: signal.getsignal(s) for s in interrupts.STOP_SIGNALS}
    received = list(interrupts._received)
    interrupts._received.clear()
    yield
    for s, handler in saved.items():
        signal.signal(s, handler)
    interrupts._received[:] = received


def test_a_stop_request_is_recorded_not_raised():
    with interrupts.StopRequests() as stops:
        os.kill(os.getpid(), signal.SIGTERM)
        assert stops.received == signal.SIGTERM
    assert interrupts.exit_code() == 143


def test_only_the_outermost_block_records_and_a_deferred_section_forwards_to_it():
    with interrupts.StopRequests() as outer:
        with interrupts.StopRequests() as inner:          # a run inside a training round
            os.kill(os.getpid(), signal.SIGINT)
            assert inner.received is None                  # the run goes on ...
        assert outer.received == signal.SIGINT             # ... and the training stops after its round
    with interrupts.StopRequests() as outer:
        with interrupts.deferred_interrupts():             # a checkpoint being written
            os.kill(os.getpid(), signal.SIGTERM)
        assert outer.received == signal.SIGTERM            # not a KeyboardInterrupt in the middle of the round


def test_outside_a_block_sigterm_raises_like_ctrl_c():
    interrupts.raise_on_sigterm()
    with pytest.raises(KeyboardInterrupt):
        os.kill(os.getpid(), signal.SIGTERM)
        signal.pthread_sigmask(signal.SIG_SETMASK, [])     # a bytecode boundary for the handler to run at
    with pytest.raises(KeyboardInterrupt), interrupts.deferred_interrupts():
        os.kill(os.getpid(), signal.SIGTERM)               # held until the section ends, then raised


def test_blocks_left_out_of_order_leave_no_stale_recorder():
    first, second = interrupts.StopRequests(), interrupts.StopRequests()
    first.__enter__()
    second.__enter__()
    first.__exit__()                                       # the outer one leaves first: the inner one records now
    os.kill(os.getpid(), signal.SIGINT)
    assert second.received == signal.SIGINT
    second.__exit__()
    assert not interrupts._active
    with interrupts.StopRequests() as fresh:               # a new block installs its handlers again
        os.kill(os.getpid(), signal.SIGTERM)
        assert fresh.received == signal.SIGTERM


def test_a_worker_process_leaves_its_signals_to_the_parent(monkeypatch):
    monkeypatch.setattr(interrupts, "_owner_pid", None)    # what leave_signals_to_parent and a forked child get
    with interrupts.StopRequests() as stops:
        assert signal.getsignal(signal.SIGTERM) is not stops._record and stops.received is None
