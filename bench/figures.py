"""What every benchmark group shares: a figure (ours against a same-run baseline), interleaved measurements,
the tripod scenario they start from."""

from __future__ import annotations

import statistics
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "tripod_flat.toml"


@dataclass(frozen=True)
class Figure:
    name: str
    ours: float
    baseline: float
    baseline_name: str
    unit: str
    #: "ratio <= x" or "ratio >= x" targets, or "" (reported only)
    target: str = ""
    #: (lowest, highest) over the interleaved pairs, for a figure that is a difference of timings
    spread: tuple[float, float] | None = None

    @property
    def ratio(self) -> float:
        return self.ours / self.baseline if self.baseline else float("inf")

    @property
    def below_noise(self) -> bool:
        """A difference whose range over the pairs includes zero: its sign is not known."""
        return self.spread is not None and self.spread[0] <= 0.0 <= self.spread[1]

    @property
    def met(self) -> bool | None:
        if not self.target or self.below_noise:
            return None
        op, value = self.target.split()[1], float(self.target.split()[2])
        return self.ratio <= value if op == "<=" else self.ratio >= value


def value_text(figure: dict) -> str:
    """A reported figure's value with its unit, and its range over the pairs where it has one."""
    text = f"{figure['ours']:.4g} {figure['unit']}"
    if figure["spread"] is not None:
        text += f" [{figure['spread'][0]:.3g} .. {figure['spread'][1]:.3g}]"
    return text


def interleaved(repeats: int, *measures: Callable[[], float]) -> list[list[float]]:
    """`repeats` rounds of every measure in turn; per measure the list of its results."""
    results: list[list[float]] = [[] for _ in measures]
    for _ in range(repeats):
        for result, measure in zip(results, measures, strict=True):
            result.append(measure())
    return results


def difference_figure(name: str, ours: list[float], whole: list[float], baseline_name: str, unit: str,
                      target: str = "") -> Figure:
    """A per-pair difference `ours` (a list) against the median of `whole`, with its range."""
    return Figure(name, statistics.median(ours), statistics.median(whole), baseline_name, unit, target,
                  (min(ours), max(ours)))


def tripod_system(changes: Mapping[str, Any] | None = None):  # noqa: ANN201 - a cosim.system.System
    """The tripod on flat ground (scenarios/tripod_flat.toml), with `changes` (cosim.scenario.scenario_variant)."""
    from cosim.scenario import load_scenario, scenario_variant
    from cosim.system import resolve

    scenario = load_scenario(SCENARIO)
    return resolve(scenario_variant(scenario, changes) if changes else scenario)
