"""The components, by name: everything the co-simulation needs to know about each beyond its FMU.

Adding a component is a folder under `components/` and one entry here. An entry gives the FMU's
build (`spec`), its verification, and, for the master layer (`cosim/`), which knows no component
by name: its log channel groups, scenario-level presets, log extras (attachments, extra topics),
run metrics and plots. An FMU that the registry does not know (a user's `fmu = "path.fmu"`) gets
`GENERIC_GROUP`: every output on one channel.

Imports of the components are deferred to the factories, so `hexapod --help` stays fast.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from components.fmi3.build import BuildResult, ModelSpec, build_fmu
from components.hooks import LogExtrasFunction, MarkersFunction, MetricsFactory, PlotFunction, Preset
from components.verification import Check

#: The channel group of an FMU without a registry entry: all its outputs, fields named as the variables.
GENERIC_GROUP = "outputs"


@dataclass(frozen=True)
class Component:
    """One registry entry."""

    name: str
    spec: Callable[[], ModelSpec]                                  #: how its FMU is built
    #: `hexapod verify NAME`: verify(fmu_path, fmus={other: path}, progress=..., **options) -> checks
    verify: Callable[..., list[Check]] | None = None
    #: the components whose FMUs its checks drive as well (the robot walks under the CPG); the caller builds them
    verify_with: tuple[str, ...] = ()
    #: log channel group -> (field, FMU variable); published on /<instance>/<group>
    channels: Mapping[str, tuple[tuple[str, str], ...]] = field(default_factory=dict)
    #: scenario keys of `[components.X]` beyond fmu/parameters/inputs, e.g. the robot's `terrain`
    presets: Mapping[str, Preset] = field(default_factory=dict)
    log_extras: LogExtrasFunction | None = None                    #: attachments and extra topics
    extra_channels: tuple[str, ...] = ()                           #: channel names of log_extras' topics
    metrics: MetricsFactory | None = None                          #: run metrics, computed as it goes
    plots: PlotFunction | None = None                              #: `hexapod analyze` plots
    markers: MarkersFunction | None = None                         #: moments every plot of the run may mark
    #: inputs that may keep their start value without a warning (e.g. a learner's monitoring input)
    optional_inputs: tuple[str, ...] = ()

    def build(self, force: bool = False, progress: Callable[[str], None] | None = None) -> BuildResult:
        """fmus/<name>.fmu, rebuilt only when its sources changed (or if forced)."""
        return build_fmu(self.spec(), force=force, progress=progress)


def _cpg() -> Component:
    from components.cpg import fmu, plots, verification

    return Component("cpg", fmu.spec, verification.all_checks, channels=fmu.CHANNELS, plots=plots.plots,
                     markers=plots.gait_changes, optional_inputs=("steer",))


def _robot() -> Component:
    from components.robot import channels, fmu, plots, verification
    from components.robot.metrics import LocomotionMetrics

    return Component("robot", fmu.spec, verification.all_checks, verify_with=("cpg",), channels=channels.GROUPS,
                     presets={"terrain": fmu.TERRAIN_PRESET, "course": fmu.COURSE_PRESET},
                     log_extras=channels.log_extras,
                     extra_channels=channels.EXTRA_CHANNELS, optional_inputs=("monitor_window",),
                     metrics=LocomotionMetrics, plots=plots.plots)


def _supervisor() -> Component:
    from components.supervisor import fmu, plots, verification

    return Component("supervisor", fmu.spec, verification.all_checks, channels=fmu.CHANNELS, plots=plots.plots,
                     optional_inputs=("position",))


def _leg_mapping() -> Component:
    from components.leg_mapping import fmu, verification

    return Component("leg_mapping", fmu.spec, verification.all_checks, verify_with=("robot",), channels=fmu.CHANNELS)


#: Name -> factory of its entry. `register` adds one (a user's component, a test's toy FMU).
COMPONENTS: dict[str, Callable[[], Component]] = {"cpg": _cpg, "robot": _robot, "supervisor": _supervisor,
                                                  "leg_mapping": _leg_mapping}


def register(name: str, factory: Callable[[], Component]) -> None:
    """Add (or replace) the entry called `name`."""
    COMPONENTS[name] = factory


def unregister(name: str) -> None:
    COMPONENTS.pop(name, None)


def component(name: str) -> Component:
    """The entry called `name` (callers check the name against COMPONENTS first)."""
    return COMPONENTS[name]()


def component_for_identifier(model_identifier: str) -> Component | None:
    """The entry whose FMU has this model identifier (entries are named after their identifier), or None."""
    return component(model_identifier) if model_identifier in COMPONENTS else None
