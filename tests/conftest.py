"""Shared fixtures and the test tiers.

Tiers by folder, each marked automatically (`-m unit`, `-m fmu`, `-m e2e`):
- tests/unit: no FMU build, no subprocess (tests/unit/conftest.py makes either an error);
- tests/fmu: in-process, with the FMUs built once per session (a cache hit when they are up to date);
- tests/e2e: the command line as typed, training, bench, SSP, Ray, long fuzzing.
"""

from __future__ import annotations

from pathlib import Path

import pytest

TIERS = ("unit", "fmu", "e2e")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    root = Path(__file__).parent
    for item in items:
        parts = Path(item.fspath).relative_to(root).parts
        if parts and parts[0] in TIERS:
            item.add_marker(getattr(pytest.mark, parts[0]))


@pytest.fixture(scope="session")
def cpg_fmu_path() -> Path:
    from components.cpg import fmu as cpg_fmu

    return cpg_fmu.build().path


@pytest.fixture(scope="session")
def robot_fmu_path() -> Path:
    from components.robot import fmu as robot_fmu

    return robot_fmu.build().path
