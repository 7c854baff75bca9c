"""The sweep's local worker processes (learning/sweep_pool.py): results in any order, a point's error raised,
a dead worker an error (multiprocessing.Pool waited for ever), and a stop that ends even a worker that never
sees its SIGTERM (Pool.terminate hung on one on CI). The workers are forked, so the fakes patched here are
theirs too."""

from __future__ import annotations

import os
import signal
import tempfile
import time
from pathlib import Path

import pytest

from components.errors import HexapodError
from cosim.scenario import load_scenario
from learning import sweep_pool
from tests.helpers import LEARN_FLAT

TASKS = [(i, {"cpg.mu": float(i)}) for i in range(6)]


def _init(scenario: object, scratch: str) -> None:
    """init_worker without resolving the scenario: the worker's real signal handling and scratch folder."""
    from cosim.interrupts import leave_signals_to_parent

    leave_signals_to_parent(ignore_sigterm=True)
    tempfile.tempdir = scratch


@pytest.fixture
def fake_points(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(sweep_pool, "init_worker", _init)
    monkeypatch.setattr(sweep_pool, "process_start_method", lambda: "fork")


def _run(on_result, workers: int = 2) -> None:
    sweep_pool.run_points(load_scenario(LEARN_FLAT), TASKS, 1.0, workers, on_result)


def test_every_point_arrives_once_and_the_scratch_folder_goes(fake_points, monkeypatch):
    def point(values: dict, stop_s: float) -> dict:
        Path(tempfile.mkdtemp(prefix="fmu-")).joinpath("x").write_text("")     # as an unpacked FMU
        return {"mu": values["cpg.mu"], "pid": os.getpid(), "scratch": tempfile.gettempdir()}

    monkeypatch.setattr(sweep_pool, "run_point", point)
    got: dict[int, dict] = {}
    _run(lambda i, result: got.setdefault(i, result))
    assert sorted(got) == list(range(6)) and all(got[i]["mu"] == i for i in got)
    assert len({r["pid"] for r in got.values()}) == 2
    scratch = Path(got[0]["scratch"])
    assert scratch.name.startswith("hexapod-sweep-") and not scratch.exists()


def test_a_points_error_is_raised_in_the_parent(fake_points, monkeypatch):
    def point(values: dict, stop_s: float) -> dict:
        if values["cpg.mu"] == 3.0:
            raise ValueError("bad point")
        return {}

    monkeypatch.setattr(sweep_pool, "run_point", point)
    with pytest.raises(HexapodError, match=r"grid point \{'cpg.mu': 3.0\}: ValueError: bad point"):
        _run(lambda i, result: None)


def test_a_worker_that_dies_is_an_error_not_a_hang(fake_points, monkeypatch):
    def point(values: dict, stop_s: float) -> dict:
        if values["cpg.mu"] == 2.0:
            os._exit(3)
        return {}

    monkeypatch.setattr(sweep_pool, "run_point", point)
    with pytest.raises(HexapodError, match="died .exit code 3"):
        _run(lambda i, result: None)


def test_a_stop_ends_busy_workers_at_once_and_removes_what_they_unpacked(fake_points, monkeypatch):
    """The CI hang: a worker that never wakes for its SIGTERM. Workers take no signal; a stop kills them, and the
    parent removes the scratch folder with what they unpacked."""
    scratch: list[Path] = []

    def point(values: dict, stop_s: float) -> dict:
        Path(tempfile.mkdtemp(prefix="fmu-")).joinpath("x").write_text("")
        if values["cpg.mu"] != 0.0:           # the first point handed out returns, the second never does
            time.sleep(600)
        return {"scratch": tempfile.gettempdir()}

    def first_result(i: int, result: dict) -> None:
        scratch.append(Path(result["scratch"]))
        raise KeyboardInterrupt

    monkeypatch.setattr(sweep_pool, "run_point", point)
    started = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        _run(first_result)
    assert time.monotonic() - started < 60 and not scratch[0].exists()


def test_a_worker_takes_no_signal_and_blocks_none(fake_points, monkeypatch):
    """After init_worker: Ctrl-C and SIGTERM ignored, and the block of children_start_deaf lifted."""
    def point(values: dict, stop_s: float) -> dict:
        return {"term": signal.getsignal(signal.SIGTERM) == signal.SIG_IGN,
                "int": signal.getsignal(signal.SIGINT) == signal.SIG_IGN,
                "blocked": sorted(int(s) for s in signal.pthread_sigmask(signal.SIG_BLOCK, []))}

    monkeypatch.setattr(sweep_pool, "run_point", point)
    got: list[dict] = []
    _run(lambda i, result: got.append(result))
    assert all(r == {"term": True, "int": True, "blocked": []} for r in got), got
    assert signal.pthread_sigmask(signal.SIG_BLOCK, []) == set()          # nor is anything left blocked here


def _broken(scenario: object, scratch: str) -> None:
    raise OSError("no FMU here")


def test_a_worker_that_cannot_start_names_why(fake_points, monkeypatch):
    monkeypatch.setattr(sweep_pool, "init_worker", _broken)
    with pytest.raises(HexapodError, match="a sweep worker could not start: OSError: no FMU here"):
        _run(lambda i, result: None)


def test_a_worker_that_ended_before_its_first_point_still_names_why(fake_points, monkeypatch):
    """The race the test above hit one run in three: the worker sends why it cannot start and exits before the
    parent hands it a point, whose send then fails on the closed pipe. Here the workers have always exited first."""
    monkeypatch.setattr(sweep_pool, "init_worker", _broken)
    started = sweep_pool._Workers.__init__

    def started_and_ended(self: sweep_pool._Workers, *args: object) -> None:
        started(self, *args)
        for process in self.processes.values():
            process.join(30)

    monkeypatch.setattr(sweep_pool._Workers, "__init__", started_and_ended)
    with pytest.raises(HexapodError, match="a sweep worker could not start: OSError: no FMU here"):
        _run(lambda i, result: None)
