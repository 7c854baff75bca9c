"""A bare FMU as a scenario: `hexapod run MODEL.fmu` runs any FMI 3.0 Co-Simulation FMU without a scenario file,
with its default experiment chosen as `fmpy simulate` chooses it (fmpy/simulation.py, simulate_fmu):

- start: the DefaultExperiment's startTime, else 0;
- stop: its stopTime, else start + 1 s;
- communication step: the Co-Simulation fixedInternalStepSize, else the DefaultExperiment's stepSize, doubled while
  the run would take more than 1000 steps; else FMPy's `auto_interval` of the run's length. Where that step does
  not divide the run, FMPy takes a short last step; this master steps on one grid, so the step is shortened to
  the nearest one that does (a `--step` given is kept, and the stop moved up to its grid as in any run).

The one component is named after the FMU's model identifier and logs every output on /<identifier>/outputs (an FMU
the registry knows, ours, logs its channel groups instead).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from fmpy.simulation import auto_interval

from components.errors import ImporterError, ScenarioError
from components.fmi3.importer import read_description
from cosim.scenario import MAX_STEP_S, MIN_STEP_S, Scenario, parse_scenario


def fmu_default_step(description: object) -> float | None:
    """The step an FMU proposes: its Co-Simulation fixedInternalStepSize, else its DefaultExperiment's stepSize."""
    fixed = description.coSimulation.fixedInternalStepSize if description.coSimulation else None
    experiment = description.defaultExperiment
    given = fixed if fixed is not None else (experiment.stepSize if experiment is not None else None)
    return float(given) if given is not None else None


def default_experiment(description: object) -> tuple[float, float, float]:
    """(start, stop, communication step) in seconds, as `fmpy simulate` takes them."""
    experiment = description.defaultExperiment
    start = float(experiment.startTime) if experiment is not None and experiment.startTime is not None else 0.0
    stop = float(experiment.stopTime) if experiment is not None and experiment.stopTime is not None else start + 1.0
    given = fmu_default_step(description)
    if given is not None:
        step = float(given)
        while (stop - start) / step > 1000:
            step *= 2
    else:
        step = float(auto_interval(stop - start))
    return start, stop, step


def on_grid(start_s: float, stop_s: float, step_s: float) -> float:
    """`step_s`, or the nearest shorter step that divides stop - start into whole steps (FMPy shortens the last
    step instead; this master steps on one grid t0 + n h, so the run still ends at the stop time)."""
    steps = (stop_s - start_s) / step_s
    if abs(steps - round(steps)) <= 1e-9 * max(1.0, steps):
        return step_s
    return (stop_s - start_s) / math.ceil(steps)


def fit_to_grid(where: str, start_s: float, stop_s: float, step_s: float, keep_step: bool,
                keys: tuple[str, str] = ("--stop-time", "--step")) -> tuple[float, float]:
    """(stop, step) of a run on one grid t0 + n h, checked (finite, the step within bounds, the stop after the
    start; ScenarioError at `keys`, the stop's and the step's): a kept step moves the stop up to its grid, as in
    any run; otherwise the step is shortened to divide the run (`on_grid`)."""
    for value, key in zip((stop_s, step_s), keys, strict=True):
        if not math.isfinite(value):
            raise ScenarioError(where, key, f"must be finite, got {value}")
    if not MIN_STEP_S <= step_s <= MAX_STEP_S:
        raise ScenarioError(where, keys[1], f"the communication step {step_s:g} s is outside {MIN_STEP_S:g} to "
                                            f"{MAX_STEP_S:g} s; give one with --step")
    if not stop_s > start_s:
        raise ScenarioError(where, keys[0], f"the stop time {stop_s:g} s is not after the start, {start_s:g} s")
    if keep_step:
        return start_s + math.ceil((stop_s - start_s) / step_s - 1e-9) * step_s, step_s
    return stop_s, on_grid(start_s, stop_s, step_s)


def scenario_for_fmu(fmu_path: Path, step_s: float | None = None, stop_s: float | None = None,
                     validate: bool = True) -> Scenario:
    """A scenario that runs `fmu_path` alone with its default experiment (`step_s`, `stop_s` override them;
    `validate` false runs a model description that does not conform to the schema)."""
    where = str(fmu_path)
    if not fmu_path.is_file():
        raise ScenarioError(where, "", "no such file" if not fmu_path.exists() else "is not a regular file")
    try:
        description = read_description(fmu_path, validate)
    except ImporterError as error:
        hint = ("; if it is known to run despite this, add --no-validate" if validate and "validate" in str(error)
                else "")
        raise ScenarioError(where, "", str(error).removeprefix(f"{where}: ") + hint) from None
    if description.coSimulation is None:
        raise ScenarioError(where, "", "the FMU has no Co-Simulation interface; hexapod runs FMI 3.0 Co-Simulation "
                                       "FMUs only")
    start, stop, step = default_experiment(description)
    stop, step = fit_to_grid(where, start, stop if stop_s is None else stop_s, step if step_s is None else step_s,
                             keep_step=step_s is not None)
    identifier = description.coSimulation.modelIdentifier
    text = (f"# {fmu_path.name} alone, with its default experiment (hexapod run MODEL.fmu)\n"
            f"[experiment]\nstart = {start!r}\nstop = {stop!r}\nstep = {step!r}\n\n"
            f"[components.{json.dumps(identifier)}]\nfmu = {json.dumps(str(fmu_path.resolve()))}\n"
            f"validate = {'true' if validate else 'false'}\n\n"
            "[logging]\ndecimation = 1      # every communication point, as fmpy records them\n")
    return parse_scenario(text, where)
