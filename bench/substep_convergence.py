"""The largest converged sub-step: every shipped scenario run at several robot sub-steps against a 0.25 ms
reference run (terrain issue, section 4).

A sub-step converges when each scenario's forward velocity, mechanical energy (eq. 23's integral of
|tau . qdot|) and foot slip in stance stay within TOLERANCE of the reference's. Some runs are decided by a
discrete event (a foot landing on the edge where a course's floor meets its sand goes one way or the other):
moving the start by a micrometre changes them by a few per cent at any sub-step. Every run is therefore an
ensemble of ENSEMBLE starts moved by 0, 1, 2, ... um along x, and a difference counts only beyond twice its
standard error. Velocities near zero (the learning scenarios start at the policy's zero action, which swings
around the origin) are compared with a floor, VELOCITY_FLOOR_CM_PER_S; so are slips near zero (straight strokes
on a rigid floor: 3.4 mm/s), against SLIP_FLOOR_MM_PER_S.

    python -m bench.substep_convergence [--stop-time S] [--ensemble N] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

from components.robot.reference import RobotConfig
from cosim.run import run_scenario
from cosim.scenario import REMOVE, Scenario, load_scenario, scenario_variant
from cosim.system import System, resolve

SCENARIO_DIR = Path(__file__).resolve().parents[1] / "scenarios"
REFERENCE_SUB_STEP_S = 0.25e-3
SUB_STEPS_S = (0.5e-3, 1e-3, 2e-3)
TOLERANCE = 0.01
#: 1 % of 5 cm/s: below it, velocity errors are measured against this instead of the reference itself.
VELOCITY_FLOOR_CM_PER_S = 0.05
#: The stroke-and-gaits issue's bar for a non-slipping stance (10 mm/s): a slip below it is compared at this scale
#: (1 % of it is 0.1 mm/s), not at its own, where a 0.05 mm/s change is a per cent.
SLIP_FLOOR_MM_PER_S = 10.0
FLOORS = {"forward_velocity_cm_per_s": VELOCITY_FLOOR_CM_PER_S, "foot_slip_mm_per_s": SLIP_FLOOR_MM_PER_S}
QUANTITIES = ("forward_velocity_cm_per_s", "mechanical_energy_j", "foot_slip_mm_per_s")
STOP_S = 20.0
ENSEMBLE = 4


@dataclass(frozen=True)
class Measurement:
    """One scenario at one sub-step: the three quantities' ensemble means and standard errors."""

    mean: dict[str, float]
    standard_error: dict[str, float]


def with_robot_parameters(scenario: Scenario, **values: object) -> Scenario:
    """The scenario with parameters set on every robot instance."""
    return scenario_variant(scenario, {f"components.{c.name}.parameters.{name}": value for c in scenario.components
                                       if c.fmu == "robot" for name, value in values.items()})


def run_values(scenario: Scenario, sub_step_s: float, stop_s: float, shift_m: float = 0.0) -> dict[str, float]:
    """The three quantities of one run, the robot's start moved by shift_m along x."""
    system = resolve(with_robot_parameters(scenario, sub_step=sub_step_s))
    if shift_m:
        system = resolve(with_robot_parameters(scenario, sub_step=sub_step_s,
                                               base_position_start=_shifted_start(system, shift_m)))
    metrics = run_scenario(system, stop_s, log=False).main_metrics
    return {q: float(getattr(metrics, q)) for q in QUANTITIES}


def _shifted_start(system: System, shift_m: float) -> list[float]:
    start = [float(x) for x in system.of_kind("robot")[0].start_values["base_position_start"]]
    return [start[0] + shift_m, start[1], start[2]]


def measure(scenario: Scenario, sub_step_s: float, stop_s: float, ensemble: int = 1) -> Measurement:
    runs = [run_values(scenario, sub_step_s, stop_s, k * 1e-6) for k in range(ensemble)]
    mean = {q: sum(r[q] for r in runs) / len(runs) for q in QUANTITIES}
    spread = {q: math.sqrt(sum((r[q] - mean[q]) ** 2 for r in runs) / (len(runs) - 1) / len(runs))
              if len(runs) > 1 else 0.0 for q in QUANTITIES}
    return Measurement(mean, spread)


def relative_error(quantity: str, value: Measurement, reference: Measurement) -> float:
    """|difference| / scale, with differences within twice their standard error counted as none."""
    floor = FLOORS.get(quantity, 0.0)
    scale = max(abs(reference.mean[quantity]), floor)
    noise = 2 * math.hypot(value.standard_error[quantity], reference.standard_error[quantity])
    difference = max(0.0, abs(value.mean[quantity] - reference.mean[quantity]) - noise)
    return difference / scale if scale > 0 else (0.0 if difference == 0 else math.inf)


def shipped_scenarios() -> list[Path]:
    """Every scenario file in scenarios/ with a robot instance."""
    return [p for p in sorted(SCENARIO_DIR.glob("*.toml"))
            if any(c.fmu == "robot" for c in load_scenario(p).components)]


def study(paths: Iterable[Path], sub_steps_s: Iterable[float] = SUB_STEPS_S, stop_s: float = STOP_S,
          ensemble: int = ENSEMBLE, progress: Callable[[str], None] | None = None) -> dict[str, dict]:
    """scenario name -> {"reference": means, "values": {ms: means}, "errors": {ms: {quantity: error}}}."""
    table: dict[str, dict] = {}
    for path in paths:
        scenario = load_scenario(path)
        if progress:
            progress(scenario.name)
        reference = measure(scenario, REFERENCE_SUB_STEP_S, stop_s, ensemble)
        row: dict = {"reference": reference.mean, "reference_se": reference.standard_error, "errors": {},
                     "values": {}}
        for h in sub_steps_s:
            result = measure(scenario, h, stop_s, ensemble)
            row["values"][h * 1e3] = result.mean
            row["errors"][h * 1e3] = {q: relative_error(q, result, reference) for q in QUANTITIES}
        row["default_ms"] = default_sub_step_s(scenario) * 1e3
        table[scenario.name] = row
    return table


def default_sub_step_s(scenario: Scenario) -> float:
    """The robot's converged default sub-step for the scenario: its terrain or course preset's. A learning
    scenario may train coarser (its own `sub_step` parameter); that is judged on what the learner sees
    (bench/learning_substep.py), not here."""
    system = resolve(without_own_sub_step(scenario))
    return float(system.of_kind("robot")[0].start_values.get("sub_step", RobotConfig().sub_step_s))


def without_own_sub_step(scenario: Scenario) -> Scenario:
    """The scenario at its terrain's converged default: its robots' own `sub_step` parameters removed."""
    own = {f"components.{c.name}.parameters.sub_step": REMOVE for c in scenario.components
           if c.fmu == "robot" and "sub_step" in c.parameters}
    return scenario_variant(scenario, own) if own else scenario


def worst_at_defaults(table: dict[str, dict]) -> tuple[float, str]:
    """The largest error of any scenario at its own default sub-step, and where it is."""
    worst, where = 0.0, ""
    for name, row in table.items():
        for quantity, error in row["errors"].get(row["default_ms"], {}).items():
            if error > worst:
                worst, where = error, f"{name} {quantity} at {row['default_ms']:g} ms"
    return worst, where


def worst_error(table: dict[str, dict], sub_step_ms: float) -> tuple[float, str]:
    """The largest relative error at a sub-step over every scenario and quantity, and where it is."""
    worst, where = 0.0, ""
    for name, row in table.items():
        for quantity, error in row["errors"][sub_step_ms].items():
            if error > worst:
                worst, where = error, f"{name} {quantity}"
    return worst, where


def largest_converged(table: dict[str, dict]) -> float | None:
    """The largest sub-step (ms) at which every smaller studied one is also within TOLERANCE, or None."""
    best = None
    for h_ms in sorted(next(iter(table.values()))["errors"]):
        if worst_error(table, h_ms)[0] > TOLERANCE:
            break
        best = h_ms
    return best


def markdown(table: dict[str, dict]) -> str:
    steps = sorted(next(iter(table.values()))["errors"])
    lines = ["| scenario | v, E, slip at 0.25 ms | " + " | ".join(f"{h:g} ms" for h in steps) + " |",
             "|---|---|" + "---|" * len(steps)]
    for name, row in table.items():
        ref = row["reference"]
        cells = [" / ".join(f"{row['errors'][h][q]:.2%}" for q in QUANTITIES) for h in steps]
        lines.append(f"| {name} | {ref['forward_velocity_cm_per_s']:.2f} cm/s, {ref['mechanical_energy_j']:.2f} J, "
                     f"{ref['foot_slip_mm_per_s']:.1f} mm/s | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop-time", type=float, default=STOP_S)
    parser.add_argument("--ensemble", type=int, default=ENSEMBLE)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    table = study(shipped_scenarios(), stop_s=args.stop_time, ensemble=args.ensemble,
                  progress=lambda name: print("...", name, flush=True))
    print(markdown(table))
    for h in sorted(next(iter(table.values()))["errors"]):
        error, where = worst_error(table, h)
        print(f"{h:g} ms: worst {error:.2%} ({where})")
    print("largest converged sub-step:", largest_converged(table), "ms")
    print("at each scenario's default sub-step: worst {:.2%} ({})".format(*worst_at_defaults(table)))
    if args.json:
        args.json.write_text(json.dumps(table, indent=1))


if __name__ == "__main__":
    main()
