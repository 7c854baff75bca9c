"""One point of a sweep: the scenario run with two inputs held at fixed values (used by the local processes of
sweep.py and by the Ray tasks of ray_backend.py)."""

from __future__ import annotations

import dataclasses
import tempfile

from cosim.master import Master
from cosim.run import run_scenario, stop_on_grid
from cosim.scenario import Scenario
from cosim.system import System, resolve
from learning.period import instance_of_kind

#: Set in each local worker process by `init_worker`.
_WORKER_SYSTEM: System | None = None


def init_worker(scenario: Scenario, scratch: str | None = None) -> None:
    """A local worker process's system, resolved once; it ignores Ctrl-C and SIGTERM (the parent's to handle), and
    its FMUs are unpacked under `scratch` (the sweep's folder, which the parent removes)."""
    global _WORKER_SYSTEM
    from cosim.interrupts import leave_signals_to_parent

    leave_signals_to_parent(ignore_sigterm=True)     # the parent kills a worker it stops (learning/sweep_pool.py)
    if scratch is not None:
        tempfile.tempdir = scratch
    _WORKER_SYSTEM = resolve(scenario)


def run_point(values: dict[str, float], stop_s: float, system: System | None = None) -> dict:
    """One grid point: the scenario with `values` ("instance.variable" -> value) as start values."""
    system = system or _WORKER_SYSTEM
    components = []
    for component in system.components:
        mine = {name.split(".", 1)[1]: v for name, v in values.items() if name.split(".", 1)[0] == component.name}
        components.append(dataclasses.replace(component, start_values={**component.start_values, **mine})
                          if mine else component)
    stop = stop_on_grid(system.scenario.experiment, stop_s)
    stop_s = stop.stop_s                     # the velocities divide by the time actually run
    half_step = stop.n_steps // 2
    robot = instance_of_kind(system, "robot")
    x: dict[int, float] = {}

    def note_x(master: Master) -> bool:     # the base's x at the start and halfway
        if master.step_index in (0, half_step):
            x[master.step_index] = float(master.get(robot, "base_position")[0])
        return False

    result = run_scenario(dataclasses.replace(system, components=tuple(components)), stop_s, log=False,
                          controller=note_x)
    m = result.main_metrics
    second_half_s = (stop.n_steps - half_step) * system.scenario.experiment.step_s
    settled = (x[0] + m.distance_m - x[half_step]) / second_half_s if half_step in x else 0.0
    return {"action": values, "forward_velocity_cm_per_s": m.forward_velocity_cm_per_s,
            "settled_velocity_cm_per_s": settled * 100,
            "mechanical_energy_j": m.mechanical_energy_j, "cost_of_transport": m.cost_of_transport,
            "lateral_drift_cm": m.lateral_drift_m * 100, "fell": m.fell, "max_joint_speed_rad_per_s":
            m.max_joint_speed_rad_per_s}
