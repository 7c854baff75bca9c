"""A bare FMU as a scenario: `hexapod run MODEL.fmu` runs any FMI 3.0 Co-Simulation FMU without a scenario file,
with its default experiment chosen as `fmpy simulate` chooses it (fmpy/simulation.py, simulate_fmu):

- start: the DefaultExperiment's startTime, else 0;
- stop: its stopTime, else start + 1 s;
- communication step: the Co-Simulation fixedInternalStepSize, else the DefaultExperiment's stepSize, doubled while
  the run would take more than 1000 steps; else FMPy's `auto_interval` of the run's length.

The one component is named after the FMU's model identifier and logs every output on /<identifier>/outputs.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from fmpy.simulation import auto_interval

from components.errors import ImporterError, ScenarioError
from components.fmi3.importer import read_description
from cosim.scenario import MAX_STEP_S, MIN_STEP_S, Scenario, parse_scenario


def default_experiment(description: object) -> tuple[float, float, float]:
    """(start, stop, communication step) in seconds, as `fmpy simulate` takes them."""
    experiment = description.defaultExperiment
    start = float(experiment.startTime) if experiment is not None and experiment.startTime is not None else 0.0
    stop = float(experiment.stopTime) if experiment is not None and experiment.stopTime is not None else start + 1.0
    fixed = description.coSimulation.fixedInternalStepSize if description.coSimulation else None
    given = fixed if fixed is not None else (experiment.stepSize if experiment is not None else None)
    if given is not None:
        step = float(given)
        while (stop - start) / step > 1000:
            step *= 2
    else:
        step = float(auto_interval(stop - start))
    return start, stop, step


def scenario_for_fmu(fmu_path: Path, step_s: float | None = None) -> Scenario:
    """A scenario that runs `fmu_path` alone with its default experiment (`step_s` overrides the step)."""
    where = str(fmu_path)
    if not fmu_path.is_file():
        raise ScenarioError(where, "", "no such file" if not fmu_path.exists() else "is not a regular file")
    try:
        description = read_description(fmu_path)
    except ImporterError as error:
        raise ScenarioError(where, "", str(error).removeprefix(f"{where}: ")) from None
    if description.coSimulation is None:
        raise ScenarioError(where, "", "the FMU has no Co-Simulation interface; hexapod runs FMI 3.0 Co-Simulation "
                                       "FMUs only")
    start, stop, step = default_experiment(description)
    step = step_s if step_s is not None else step
    if not (math.isfinite(step) and MIN_STEP_S <= step <= MAX_STEP_S):
        raise ScenarioError(where, "--step", f"the communication step {step:g} s is outside {MIN_STEP_S:g} to "
                                             f"{MAX_STEP_S:g} s; give one with --step")
    identifier = description.coSimulation.modelIdentifier
    text = (f"# {fmu_path.name} alone, with its default experiment (hexapod run MODEL.fmu)\n"
            f"[experiment]\nstart = {start!r}\nstop = {stop!r}\nstep = {step!r}\n\n"
            f"[components.{json.dumps(identifier)}]\nfmu = {json.dumps(str(fmu_path.resolve()))}\n\n"
            "[logging]\ndecimation = 1      # every communication point, as fmpy records them\n")
    return parse_scenario(text, where)
