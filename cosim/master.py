"""The master algorithm: fixed-step co-simulation of the FMUs of a System. It knows FMUs and connections only.

- Communication points t_n = t0 + n h; inputs are held constant over a step (zero-order hold).
- Jacobi: every input is set from the outputs at t_n, then every FMU steps. Gauss-Seidel: FMUs step
  one after the other in the order of the connection graph (sources first; a cycle is cut at the
  FMU declared first), each taking its inputs from the newest outputs.
- Rollback: when an FMU returns Discard and all FMUs can save their state, every FMU goes back to
  the state at t_n and the step is retried as two half steps (recursively, at most
  `max_step_halvings` times); the run then goes on on the nominal grid. Otherwise MasterError.
- The API the learning env needs: `reset()`, `step()`, `advance(t)`, `get`/`set` by name,
  `save_state()`/`restore_state()`. Same scenario and seed: bit-identical results.
"""

from __future__ import annotations

import re
from collections import defaultdict
from dataclasses import dataclass

import numpy as np
from fmpy.fmi3 import fmi3Discard

from components.errors import FmuCallError, HexapodError, InstabilityError, MasterError, ScenarioError
from components.fmi3.importer import FmuInstance
from components.fmi3.raw import PreparedCall
from components.fmi3.types import TYPES
from cosim.scenario import ALGORITHMS, Connection
from cosim.system import System


@dataclass(frozen=True)
class MasterEvent:
    """Something the log should show: a rollback, a retried step."""

    time_s: float
    kind: str
    component: str
    detail: str


@dataclass(frozen=True)
class SystemState:
    """Every FMU's serialized state at communication point `step_index`."""

    step_index: int
    fmu_states: dict[str, bytes]


def step_order(component_names: list[str], connections: tuple[Connection, ...]) -> list[str]:
    """Gauss-Seidel order: a topological order of the connection graph, declaration order among equals;
    a cycle is broken by taking the first-declared FMU still waiting."""
    sources: dict[str, set[str]] = {name: set() for name in component_names}
    for c in connections:
        if c.source.component != c.target.component:
            sources[c.target.component].add(c.source.component)
    order: list[str] = []
    waiting = list(component_names)
    while waiting:
        ready = [n for n in waiting if sources[n] <= set(order)]
        chosen = ready[0] if ready else waiting[0]
        order.append(chosen)
        waiting.remove(chosen)
    return order


class _Input:
    """One input variable fed by one or more connections (whole array, or elements)."""

    def __init__(self, target: FmuInstance, variable: str) -> None:
        self.target, self.variable = target, variable
        self.is_array = target.ref(variable).is_array
        self.buffer = np.array(np.atleast_1d(target.get(variable)), dtype=TYPES[target.ref(variable).type].dtype)
        self.feeds: list[tuple[FmuInstance, str, int | None, int | None]] = []
        self._direct: tuple[FmuInstance, PreparedCall, PreparedCall] | None = None

    def transfer(self) -> None:
        if self._direct is None and len(self.feeds) == 1 and self.feeds[0][2] is None and self.feeds[0][3] is None:
            source, variable, _, _ = self.feeds[0]          # whole variable to whole variable: no copies
            get, values = source.getter(variable)
            self._direct = (source, get, self.target.setter(self.variable, values))
        if self._direct is not None:
            source, get, set_target = self._direct
            source.call(get)
            self.target.call(set_target)
            return
        for source, variable, source_index, target_index in self.feeds:
            value = source.get(variable)
            if source_index is not None:
                value = value[source_index]
            if target_index is None:
                self.buffer[:] = value
            else:
                self.buffer[target_index] = value
        self.target.set(self.variable, self.buffer if self.is_array else self.buffer[0])


def _start_value_error(system: System, error: FmuCallError) -> ScenarioError:
    """An FMU that refused the scenario's start values, at the scenario's key path (the value's, when known)."""
    config = next(c for c in system.scenario.components if c.name == error.instance)
    said = " | ".join(m.split("] ", 1)[-1].removeprefix(f"{error.function}: ") for m in error.messages[-2:])
    # the value being set, or else the first of the scenario's values that the FMU's message names
    named = error.variable or next((n for n in (*config.parameters, *config.inputs)
                                    if re.search(rf"\b{re.escape(n)}\b", said)), None)
    key = f"components.{config.name}"
    if named in config.parameters:
        key += f".parameters.{named}"
    elif named in config.inputs:
        key += f".inputs.{named}"
    elif named is not None and config.presets:
        key += "." + next(iter(config.presets))
    said = said or f"status {error.status}"
    return ScenarioError(str(system.scenario.path), key, f"the FMU refused its start values at initialization "
                                                         f"({error.function}): {said}")


class Master:
    """Instantiates the FMUs of `system` and steps them; `close()` (or a with block) frees them."""

    def __init__(self, system: System, algorithm: str | None = None, stop_s: float | None = None) -> None:
        """`stop_s`: the run ends there; each FMU is told so at initialization (FMI 3.0 stopTimeDefined) and the
        master steps no further. None (an episode's length is not known): no stop time is given."""
        self.system = system
        self.stop_s = stop_s
        experiment = system.scenario.experiment
        self.algorithm = algorithm or experiment.algorithm
        if self.algorithm not in ALGORITHMS:
            raise HexapodError(f"unknown master algorithm '{self.algorithm}'; known: {', '.join(ALGORITHMS)}")
        self.start_s, self.step_s = experiment.start_s, experiment.step_s
        self.max_step_halvings = experiment.max_step_halvings
        self.order = step_order([c.name for c in system.components], system.connections)
        #: every FMU can get and set its state: a Discarded step can be rolled back
        self.can_roll_back = all(c.can_save_state for c in system.components)
        #: ... and serialize it: `save_state` / `restore_state` (episode resets) work
        self.can_save_state = self.can_roll_back and all(c.can_serialize_state for c in system.components)
        self.step_index = 0
        self.events: list[MasterEvent] = []
        self.instances: dict[str, FmuInstance] = {}
        self._inputs: dict[str, list[_Input]] = {}
        self._initialized = False
        try:
            for component in system.components:
                self.instances[component.name] = FmuInstance(component.fmu_path, component.name,
                                                             validate=component.validate)
            self.reset()
        except FmuCallError as error:
            self.close()
            if error.function.startswith(("fmi3Set", "fmi3ExitInitializationMode")):
                raise _start_value_error(system, error) from None
            raise
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------------ life cycle

    def reset(self, start_values: dict[str, dict[str, object]] | None = None) -> None:
        """Every FMU back to its start values at t0 (fmi3Reset, then initialization); inputs exchanged.

        `start_values`: instance -> variable -> value, replacing the scenario's for this reset only (e.g. a
        randomised initial state of an episode)."""
        overrides = start_values or {}
        unknown = set(overrides) - set(self.instances)
        if unknown:
            raise HexapodError(f"reset: no component(s) {', '.join(sorted(unknown))}; the system has: "
                               f"{', '.join(self.instances)}")
        for component in self.system.components:
            instance = self.instances[component.name]
            resized = [n for n in overrides.get(component.name, {})
                       if component.variables.get(n) and component.variables[n].causality == "structuralParameter"]
            if resized:
                raise HexapodError(f"reset: {component.name}.{resized[0]} is a structural parameter (it sizes "
                                   "arrays, and the log's channels with them); set it in the scenario")
            if self._initialized:
                instance.reset()
            instance.initialize(self.start_s, {**component.start_values, **overrides.get(component.name, {})},
                                self.stop_s)
        self._initialized = True
        self.step_index = 0
        self.events.clear()
        self._inputs = self._wire()
        for name in self.order:
            self._exchange(name)

    def _wire(self) -> dict[str, list[_Input]]:
        inputs: dict[tuple[str, str], _Input] = {}
        for c in self.system.connections:
            key = (c.target.component, c.target.variable)
            if key not in inputs:
                inputs[key] = _Input(self.instances[c.target.component], c.target.variable)
            inputs[key].feeds.append((self.instances[c.source.component], c.source.variable, c.source.index,
                                      c.target.index))
        by_component: dict[str, list[_Input]] = defaultdict(list)
        for (component, _), item in inputs.items():
            by_component[component].append(item)
        return dict(by_component)

    def close(self) -> None:
        for instance in self.instances.values():
            instance.close()
        self.instances.clear()

    def __enter__(self) -> Master:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ stepping

    @property
    def time_s(self) -> float:
        return self.start_s + self.step_index * self.step_s

    def _exchange(self, component: str) -> None:
        for item in self._inputs.get(component, ()):
            item.transfer()

    def _advance_all(self, target_s: float) -> None:
        # an FMU may be set back to an earlier state whenever rollback (or an episode reset) is possible
        no_going_back = not self.can_roll_back
        if self.algorithm == "jacobi":
            for name in self.order:
                self._exchange(name)
            for name in self.order:
                self.instances[name].do_step_to(target_s, no_going_back)
        else:
            for name in self.order:
                self._exchange(name)
                self.instances[name].do_step_to(target_s, no_going_back)

    def _attempt(self, start_s: float, target_s: float, halvings: int) -> None:
        """Advance every FMU from start_s to target_s, splitting the interval on Discard."""
        if self.can_roll_back:
            for instance in self.instances.values():
                instance.snapshot()
        try:
            self._advance_all(target_s)
            return
        except FmuCallError as error:
            if error.status != fmi3Discard:
                raise MasterError(error.instance, start_s, str(error)) from None
            if not self.can_roll_back:
                raise MasterError(error.instance, start_s, f"{error}; no rollback: not every FMU can save its "
                                                           "state") from None
            if halvings >= self.max_step_halvings:
                raise InstabilityError(error.instance, start_s, f"{error}; still discarded after "
                                                                f"{self.max_step_halvings} step halvings") from None
            cause = error
        for instance in self.instances.values():
            instance.rollback()
        middle = start_s + (target_s - start_s) / 2
        self.events.append(MasterEvent(start_s, "rollback", cause.instance,
                                       f"step {target_s - start_s:.3g} s discarded, retried as two halves: "
                                       + " | ".join(cause.messages[-1:])))
        self._attempt(start_s, middle, halvings + 1)
        self._attempt(middle, target_s, halvings + 1)

    def step(self) -> None:
        """One communication step, to t0 + (n + 1) h."""
        target_s = self.start_s + (self.step_index + 1) * self.step_s
        if self.stop_s is not None and target_s > self.stop_s + 1e-9 * self.step_s:
            raise HexapodError(f"a step to {target_s:.10g} s would pass the stop time the FMUs were given, "
                               f"{self.stop_s:.10g} s")
        self._attempt(self.time_s, target_s, 0)
        self.step_index += 1

    def advance(self, time_s: float) -> None:
        """Step until the communication point at or just after time_s."""
        while self.time_s < time_s - 1e-9 * self.step_s:
            self.step()

    # ------------------------------------------------------------------ values and state

    def get(self, component: str, variable: str) -> np.ndarray | float | int | bool:
        return self._instance(component).get(variable)

    def set(self, component: str, variable: str, value: object) -> None:
        """Set an input or tunable parameter; a connected input is overwritten at the next exchange."""
        self._instance(component).set(variable, value)

    def _instance(self, component: str) -> FmuInstance:
        try:
            return self.instances[component]
        except KeyError:
            raise HexapodError(f"no component '{component}'; the system has: {', '.join(self.instances)}") from None

    def save_state(self) -> SystemState:
        """Every FMU's serialized state at the current communication point."""
        if not self.can_save_state:
            raise HexapodError("not every FMU of this system can get, set and serialize its state")
        return SystemState(self.step_index, {name: i.get_state() for name, i in self.instances.items()})

    def restore_state(self, state: SystemState) -> None:
        """Back to a state from `save_state` (of this master); the run goes on from its communication point."""
        self.step_index = state.step_index
        for name, instance in self.instances.items():
            instance.set_state(state.fmu_states[name], self.time_s)
