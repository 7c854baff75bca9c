"""The agent's action period, written once: apply an action, run one period, read how it ended.

The gymnasium env (training) steps the master through the period itself; the policy controller of
`hexapod evaluate` lets `run_scenario` step it (so the run is logged) and calls the same pieces at
the period's boundaries. Both end an episode on the same events: a Table 7 safety event, or the
physics leaving its valid region (a MasterError: the step failed after every allowed halving).
"""

from __future__ import annotations

import numpy as np

from components.errors import MasterError, ScenarioError
from cosim.master import Master
from cosim.system import System
from learning.config import LearningConfig, check_action_inputs
from learning.features import Observer, Reading, action_values, safety_event


def instance_of_kind(system: System, kind: str) -> str:
    """The first instance of a registry component (the robot, the CPG), or an error naming what the scenario has."""
    found = system.of_kind(kind)
    if not found:
        raise ScenarioError(str(system.scenario.path), "components", f"learning needs a '{kind}' component; the "
                            f"scenario has: {', '.join(c.name for c in system.components)}")
    return found[0].name


def instability_event(error: MasterError) -> str:
    """The termination of an episode whose physics failed."""
    return f"instability: {error.cause[:120]}"


class ActionPeriods:
    """Applies actions to a master's CPG inputs and runs or ends its action periods."""

    def __init__(self, master: Master, config: LearningConfig) -> None:
        system = master.system
        self.master, self.config = master, config
        check_action_inputs(config, system)
        self.robot, self.cpg = instance_of_kind(system, "robot"), instance_of_kind(system, "cpg")
        step_s = system.scenario.experiment.step_s
        self.steps_per_action = round(config.action_period_s / step_s)
        if abs(self.steps_per_action * step_s - config.action_period_s) > 1e-9:
            raise ScenarioError(str(system.scenario.path), "learning.action_period",
                                f"{config.action_period_s} s is not a whole number of {step_s} s steps")
        self.observer = Observer(master, self.robot, self.cpg)
        self.window = 0           #: the robot's statistics window (monitor_window), one per period

    def initial_action(self) -> np.ndarray:
        """The normalised action (n_actions,) of the inputs' current values (the scenario's start values)."""
        return np.array([spec.normalized(float(self.master.get(spec.component, spec.variable)))
                         for spec in self.config.actions], dtype=np.float32)

    def apply(self, action: np.ndarray) -> tuple[np.ndarray, dict[str, float]]:
        """Set the inputs of `action` (n_actions,) in [-1, 1] (clipped) and open the period's window; the action
        as applied and the input values."""
        action = np.clip(np.asarray(action, dtype=np.float32).reshape(len(self.config.actions)), -1.0, 1.0)
        values = action_values(self.config, action)
        for name, value in values.items():
            component, variable = name.split(".", 1)
            self.master.set(component, variable, value)
        self.new_window()
        return action, values

    def new_window(self) -> None:
        """Restart the robot's window statistics (peaks, clearance, falls) for the coming period."""
        self.window += 1
        self.master.set(self.robot, "monitor_window", self.window)

    def run(self) -> str | None:
        """Step the master through one period; the instability that cut it short, or None."""
        try:
            for _ in range(self.steps_per_action):
                self.master.step()
        except MasterError as error:   # the physics left its valid region: an unrecoverable state
            return instability_event(error)
        return None

    def end(self, failure: str | None = None) -> tuple[Reading, str | None]:
        """The reading at the period's end and the event that ends the episode there (`failure`, else a Table 7
        safety event, else None)."""
        after = self.observer.read()
        return after, failure or safety_event(after, self.config.safety)
