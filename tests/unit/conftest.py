"""The unit tier builds no FMU and starts no process: either is an error here, so the tier stays fast and a test
that needs more is moved to tests/fmu or tests/e2e. Every FMU build, even a cache hit, asks the compiler for its
version (the build token hashes it) through subprocess, so refusing processes refuses builds too."""

from __future__ import annotations

import multiprocessing.util
import os
import subprocess

import fmpy  # noqa: F401 - its import runs ldconfig (ctypes.util.find_library): done here, before the guard
import pytest

from components.fmi3 import build


class TierError(AssertionError):
    """A unit test reached for an FMU build or a subprocess."""


@pytest.fixture(autouse=True)
def _no_builds_or_processes(monkeypatch: pytest.MonkeyPatch) -> None:
    def refuse(what: str):  # noqa: ANN202 - a stand-in of any signature
        def refused(*args: object, **kwargs: object) -> None:
            raise TierError(f"a unit test {what}; move it to tests/fmu or tests/e2e")
        return refused

    monkeypatch.setattr(subprocess, "Popen", refuse("started a process (an FMU build starts the compiler)"))
    monkeypatch.setattr(os, "fork", refuse("forked a process"))
    monkeypatch.setattr(multiprocessing.util, "spawnv_passfds", refuse("spawned a process"))
    build.compiler_version.cache_clear()          # a build asks again, and so reaches the refused Popen


@pytest.fixture(scope="session")
def cpg_fmu_path() -> None:
    raise TierError("a unit test asked for the CPG FMU; move it to tests/fmu")


@pytest.fixture(scope="session")
def robot_fmu_path() -> None:
    raise TierError("a unit test asked for the robot FMU; move it to tests/fmu")
