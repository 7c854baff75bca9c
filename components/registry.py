"""The components that have an FMU, by name, with their build and verification entry points."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from components.fmi3.build import BuildResult
from components.verification import Check


@dataclass(frozen=True)
class Component:
    name: str
    build: Callable[..., BuildResult]
    verify: Callable[..., list[Check]]


def _cpg() -> Component:
    from components.cpg import fmu, verification

    def verify(fmu_path: Path, basin_samples: int = 40, progress: Callable[[str], None] | None = None) -> list[Check]:
        return verification.all_checks(fmu_path, basin_samples=basin_samples, progress=progress)

    return Component("cpg", fmu.build, verify)


#: Name -> factory (imports are deferred so `hexapod --help` stays fast).
COMPONENTS: dict[str, Callable[[], Component]] = {"cpg": _cpg}


def component(name: str) -> Component:
    if name not in COMPONENTS:
        raise KeyError(name)
    return COMPONENTS[name]()
