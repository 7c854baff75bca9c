"""A scenario checked against its FMUs and the component registry: paths, variables, causalities,
types, units, sizes, ranges, presets and log channels.

`resolve(scenario)` builds the FMUs it names (cached), reads their model descriptions and returns
a `System`: what the master instantiates. Mistakes raise ScenarioError with the key path;
inputs that nothing drives and no value sets are returned as warnings.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass, field
from pathlib import Path

from components.errors import ImporterError, PresetError, ScenarioError
from components.fmi3.importer import VariableRef, check_importable, read_description, unexchangeable, variable_refs
from components.fmi3.types import TYPES
from components.fmi3.values import check_range, convert
from components.registry import COMPONENTS, GENERIC_GROUP, Component, component, component_for_identifier
from cosim.channels import EVENTS_CHANNEL, Channel, make_channels
from cosim.scenario import ComponentConfig, Connection, Endpoint, Scenario, Value


@dataclass(frozen=True)
class ResolvedComponent:
    """One FMU instance, checked."""

    name: str                               #: instance name
    fmu_path: Path
    model_identifier: str
    variables: dict[str, VariableRef]
    can_save_state: bool                    #: canGetAndSetFMUState (rollback, save_state)
    can_serialize_state: bool               #: canSerializeFMUState (save_state)
    start_values: dict[str, Value]          #: parameters and input start values, set during initialization
    kind: str | None                        #: its registry entry, or None for an FMU the registry does not know
    channels: tuple[Channel, ...]           #: every log channel it has (before logging.channels selects)
    token: str                              #: the instantiation token (recorded in the log)
    validate: bool = True                   #: the model description was checked against the FMI schema

    def entry(self) -> Component | None:
        """Its registry entry."""
        return component(self.kind) if self.kind else None


@dataclass(frozen=True)
class System:
    scenario: Scenario
    components: tuple[ResolvedComponent, ...]
    connections: tuple[Connection, ...]
    warnings: tuple[str, ...] = field(default=())
    #: the channel names logging.channels may hold (groups, extra topics, events)
    channel_names: tuple[str, ...] = ()

    def component(self, name: str) -> ResolvedComponent:
        return next(c for c in self.components if c.name == name)

    def of_kind(self, kind: str) -> list[ResolvedComponent]:
        """The instances of registry entry `kind`."""
        return [c for c in self.components if c.kind == kind]


#: The largest array size a structural parameter may set (each communication point logs every element).
MAX_STRUCTURAL_SIZE = 10**6


def _fmu_path(config: ComponentConfig, scenario: Scenario, key: str) -> Path:
    if config.fmu in COMPONENTS:
        return component(config.fmu).build().path
    path = Path(config.fmu)
    if not path.is_absolute():
        path = scenario.path.parent / path
    if path.suffix != ".fmu":
        close = difflib.get_close_matches(config.fmu, list(COMPONENTS), n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise ScenarioError(str(scenario.path), key, f"'{config.fmu}' is neither a component "
                            f"({', '.join(COMPONENTS)}){hint} nor an .fmu file")
    if not path.is_file():
        what = ("is a directory (an unpacked FMU?); name the .fmu archive" if path.is_dir() else
                "is not a regular file" if path.exists() else "does not exist")
        raise ScenarioError(str(scenario.path), key, f"FMU file {path} {what}")
    return path


def unknown_variable(component_name: str, name: str, variables: dict[str, VariableRef]) -> str:
    close = difflib.get_close_matches(name, list(variables), n=3)
    hint = f" (did you mean {', '.join(close)}?)" if close else ""
    return f"{component_name} has no variable '{name}'{hint}"


def article(word: str) -> str:
    return "an" if word[0] in "aeiou" else "a"


def _check_value(value: Value, info: VariableRef) -> str | None:
    """Why `value` (from TOML: a number, bool, string or a list of them) does not fit `info`, or None. A TOML
    integer sets any integer type or a Float; a string sets a String, an Enumeration (by item name) or a Binary
    (hexadecimal digits)."""
    values = value if isinstance(value, list) else [value]
    if len(values) != info.count:
        return f"{info.name} holds {info.count} value(s), got {len(values)}"
    reason = unexchangeable(info)
    if reason:
        return f"{info.name}: {reason}; scenarios cannot set it"
    for i, v in enumerate(values):
        label = info.name + (f"[{i}]" if info.is_array else "")
        try:
            check_range(convert(TYPES[info.type], v, label, info.items), label, (info.min, info.max), info.items)
        except ValueError as error:
            return str(error)
    return None


def _preset_values(config: ComponentConfig, entry: Component | None, path: str, prefix: str) -> dict[str, Value]:
    values: dict[str, Value] = {}
    known = entry.presets if entry else {}
    order = list(known)
    for key, choice in sorted(config.presets.items(), key=lambda kv: order.index(kv[0]) if kv[0] in order else -1):
        if key not in known:
            close = difflib.get_close_matches(key, [*known, "fmu", "parameters", "inputs", "validate"], n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            offered = f"; {config.name} offers: {', '.join(known)}" if known else f"; {config.name} has no presets"
            owners = [name for name in COMPONENTS if key in component(name).presets]
            offered += f" ({key} belongs to: {', '.join(owners)})" if owners else ""
            raise ScenarioError(path, f"{prefix}.{key}", f"unknown key '{key}'{hint}{offered}")
        preset = known[key]
        if preset.choices and not isinstance(choice, str):
            raise ScenarioError(path, f"{prefix}.{key}", f"expected a string (one of {', '.join(preset.choices)}), "
                                                          f"got {type(choice).__name__}")
        if preset.choices and choice not in preset.choices:
            raise ScenarioError(path, f"{prefix}.{key}", f"unknown {key} '{choice}'; known: "
                                                          f"{', '.join(preset.choices)}")
        try:
            chosen = preset.values(choice)
        except PresetError as error:
            raise ScenarioError(path, f"{prefix}.{key}{error.key_suffix}", error.message) from None
        overlap = sorted(set(chosen) & set(values))
        if overlap:                          # two presets setting the same parameters: one would silently win
            first = next(k for k in config.presets
                         if k != key and set(known[k].values(config.presets[k])) & set(chosen))
            raise ScenarioError(path, f"{prefix}.{key}", f"'{key}' and '{first}' both set {', '.join(overlap[:3])}"
                                                          f"{', ...' if len(overlap) > 3 else ''}; give one of them")
        values.update(chosen)
    return values


def _start_values(config: ComponentConfig, variables: dict[str, VariableRef], scenario: Scenario,
                  entry: Component | None) -> dict[str, Value]:
    path, prefix = str(scenario.path), f"components.{config.name}"
    values = _preset_values(config, entry, path, prefix)
    for section, causality in (("parameters", "parameter"), ("inputs", "input")):
        for name, value in getattr(config, section).items():
            key = f"{prefix}.{section}.{name}"
            if name not in variables:
                raise ScenarioError(path, key, unknown_variable(config.name, name, variables))
            info = variables[name]
            if info.causality != causality and not (causality == "parameter"
                                                    and info.causality == "structuralParameter"):
                hint = f"; put it under {info.causality}s" if info.causality in ("parameter", "input") else ""
                raise ScenarioError(path, key, f"{config.name}.{name} is {article(info.causality)} "
                                               f"{info.causality}, not {article(causality)} {causality}{hint}")
            message = _check_value(value, info)
            if message:
                raise ScenarioError(path, key, message)
            values[name] = value
    return values


def _named(endpoint: Endpoint, components: dict[str, ResolvedComponent]) -> Endpoint:
    """`x[1]` as the scalar variable named `x[1]` when the FMU has that and no variable `x` (scalarised FMUs, FMI
    2.0-style names); else as given."""
    resolved = components.get(endpoint.component)
    if endpoint.index is None or resolved is None or endpoint.variable in resolved.variables:
        return endpoint
    scalar = f"{endpoint.variable}[{endpoint.index}]"
    return Endpoint(endpoint.component, scalar) if scalar in resolved.variables else endpoint


def _check_connection(index: int, connection: Connection, components: dict[str, ResolvedComponent],
                      path: str) -> None:
    key = f"connections[{index}]"

    def info(endpoint: Endpoint, side: str) -> VariableRef:
        variables = components[endpoint.component].variables
        if endpoint.variable not in variables:
            raise ScenarioError(path, f"{key}.{side}",
                                unknown_variable(endpoint.component, endpoint.variable, variables))
        found = variables[endpoint.variable]
        if endpoint.index is not None and not found.is_array:
            raise ScenarioError(path, f"{key}.{side}", f"{endpoint}: {found.name} is a scalar; an index picks an "
                                                        "element of an array")
        if endpoint.index is not None and endpoint.index >= found.count:
            raise ScenarioError(path, f"{key}.{side}", f"{endpoint}: index out of range ({found.name} holds "
                                                        f"{found.count} values)")
        return found

    source, target = info(connection.source, "from"), info(connection.target, "to")
    for endpoint, found in ((connection.source, source), (connection.target, target)):
        if unexchangeable(found):
            raise ScenarioError(path, key, f"{endpoint} is {'a clocked ' + found.type if found.clocked else found.type}"
                                           "; a connection joins variables the importer exchanges outside event "
                                           "mode (every FMI 3.0 type but Clock, not clocked)")
    for side, endpoint, found, wanted, verb in (("from", connection.source, source, "output", "starts at"),
                                                ("to", connection.target, target, "input", "ends at")):
        if found.causality != wanted:
            raise ScenarioError(path, f"{key}.{side}", f"{endpoint} is {article(found.causality)} {found.causality}; "
                                                        f"a connection {verb} an {wanted}")
    if source.type != target.type or source.items != target.items:
        what = (f"{source.type}, {connection.target} is {target.type}" if source.type != target.type else
                f"an enumeration of {source.items}, {connection.target} of {target.items}")
        raise ScenarioError(path, key, f"type mismatch: {connection.source} is {what} (a connection joins "
                                       "variables of one type; FMI converts none)")
    if source.unit != target.unit:
        raise ScenarioError(path, key, f"unit mismatch: {connection.source} is in {source.unit or 'no unit'}, "
                                       f"{connection.target} in {target.unit or 'no unit'}")
    size = (1 if connection.source.index is not None else source.count,
            1 if connection.target.index is not None else target.count)
    if size[0] != size[1]:
        raise ScenarioError(path, key, f"size mismatch: {connection.source} has {size[0]} value(s), "
                                       f"{connection.target} {size[1]}")


def _driven_inputs(connections: tuple[Connection, ...], path: str) -> set[tuple[str, str, int | None]]:
    driven: dict[tuple[str, str, int | None], int] = {}
    for i, connection in enumerate(connections):
        t = connection.target
        clash = [k for k in driven if k[0] == t.component and k[1] == t.variable
                 and (k[2] is None or t.index is None or k[2] == t.index)]
        if clash:
            raise ScenarioError(path, f"connections[{i}].to",
                                f"{t} is already driven by connections[{driven[clash[0]]}]")
        driven[(t.component, t.variable, t.index)] = i
    return set(driven)


def _has_interface(entry: Component, variables: dict[str, VariableRef]) -> bool:
    """Whether the FMU has every variable the entry's log channels read (the registry's own FMU does; its
    scalar-interface build, with `q[0]` ... `q[17]` in place of `q`, does not)."""
    named = {variable for fields in entry.channels.values() for _, variable in fields}
    return all(name in variables for name in named)


def _channel_groups(entry: Component | None, variables: dict[str, VariableRef]) -> dict[str, tuple]:
    """The entry's channel groups, or every output on GENERIC_GROUP for an FMU the registry does not know."""
    if entry is not None:
        return dict(entry.channels)
    outputs = tuple((v.name, v.name) for v in variables.values() if v.causality == "output" and not unexchangeable(v))
    return {GENERIC_GROUP: outputs} if outputs else {}


def _sized_variables(description: object, config: ComponentConfig, path: str, key: str) -> dict[str, VariableRef]:
    """The FMU's variables, arrays sized by the structural parameters the scenario sets (else their starts)."""
    sizing = {d.variable.name if d.variable is not None else None
              for v in description.modelVariables for d in v.dimensions or [] if d.start is None}
    declared = {v.name: v for v in description.modelVariables}
    structural = {}
    for name, value in config.parameters.items():
        if name in sizing and name in declared and declared[name].causality == "structuralParameter":
            fmi = TYPES.get(declared[name].type)
            if fmi is None or fmi.kind != "integer" or isinstance(value, list):
                raise ScenarioError(path, f"{key}.parameters.{name}", f"{name} sizes arrays: a whole number, got "
                                                                       f"{value!r}")
            try:
                structural[name] = convert(fmi, value, name)
            except ValueError as error:
                raise ScenarioError(path, f"{key}.parameters.{name}", str(error)) from None
            if not 0 <= structural[name] <= MAX_STRUCTURAL_SIZE:
                raise ScenarioError(path, f"{key}.parameters.{name}", f"{name} = {value} sizes arrays; at most "
                                                                       f"{MAX_STRUCTURAL_SIZE} here")
    try:
        return variable_refs(description, structural)
    except ImporterError as error:
        raise ScenarioError(path, f"{key}.fmu", str(error)) from None


def _resolve_component(config: ComponentConfig, scenario: Scenario, warnings: list[str]) -> ResolvedComponent:
    path, key = str(scenario.path), f"components.{config.name}"
    fmu_path = _fmu_path(config, scenario, f"{key}.fmu")
    try:
        description = read_description(fmu_path, validate=config.validate)
        check_importable(description, str(fmu_path))
    except ImporterError as error:
        hint = ("; if the FMU is known to run despite this, set validate = false for it"
                if config.validate and "does not validate" in str(error) else "")
        raise ScenarioError(path, f"{key}.fmu", f"{error}{hint}") from None
    if not config.validate:
        warnings.append(f"{path}: {key}: validate = false: {fmu_path.name} is used without checking its model "
                        "description against the FMI 3.0 schema")
    variables = _sized_variables(description, config, path, key)
    for info in variables.values():
        reason = unexchangeable(info) if info.causality == "output" else None
        if reason:
            warnings.append(f"{path}: {key}: output {info.name} ({info.type}) is not logged: {reason}")
    identifier = description.coSimulation.modelIdentifier
    entry = component(config.fmu) if config.fmu in COMPONENTS else component_for_identifier(identifier)
    if entry is not None and config.fmu not in COMPONENTS and not _has_interface(entry, variables):
        warnings.append(f"{path}: {key}: {fmu_path.name} has the model identifier of the '{entry.name}' component "
                        "but not its variables (a scalar-interface build?); it runs as an FMU the registry does "
                        "not know, every output logged")
        entry = None
    channels = make_channels(config.name, _channel_groups(entry, variables), variables)
    cs = description.coSimulation
    return ResolvedComponent(config.name, fmu_path, identifier, variables, bool(cs.canGetAndSetFMUstate),
                             bool(cs.canSerializeFMUstate), _start_values(config, variables, scenario, entry),
                             entry.name if entry else None, tuple(channels), description.instantiationToken or "",
                             config.validate)


def _channel_names(components: dict[str, ResolvedComponent]) -> tuple[str, ...]:
    names = [EVENTS_CHANNEL]
    for resolved in components.values():
        names += [c.group for c in resolved.channels]
        entry = resolved.entry()
        names += list(entry.extra_channels if entry else ())
    return tuple(dict.fromkeys(names))


def _check_logging(scenario: Scenario, names: tuple[str, ...]) -> None:
    requested = scenario.logging.channels
    unknown = [c for c in requested or () if c not in names]
    if unknown:
        raise ScenarioError(str(scenario.path), "logging.channels",
                            f"unknown channel(s) {unknown}; this scenario's components have: {', '.join(names)}")


def resolve(scenario: Scenario) -> System:
    """Check the scenario against its FMUs and the registry (building FMUs if needed)."""
    path = str(scenario.path)
    warnings: list[str] = []
    components = {config.name: _resolve_component(config, scenario, warnings) for config in scenario.components}
    connections = tuple(Connection(_named(c.source, components), _named(c.target, components))
                        for c in scenario.connections)
    for i, connection in enumerate(connections):
        _check_connection(i, connection, components, path)
    driven = _driven_inputs(connections, path)
    for resolved in components.values():
        entry = resolved.entry()
        optional = entry.optional_inputs if entry else ()
        for info in resolved.variables.values():
            undriven = not any(d[0] == resolved.name and d[1] == info.name for d in driven)
            if info.causality == "input" and info.name not in resolved.start_values and info.name not in optional \
                    and undriven:
                warnings.append(f"{path}: {resolved.name}.{info.name} is an input that nothing drives and no "
                                "value sets; it keeps its start value")
    names = _channel_names(components)
    _check_logging(scenario, names)
    return System(scenario, tuple(components.values()), connections, tuple(warnings), names)


def load_system(path: Path | str) -> System:
    """Parse and resolve a scenario file."""
    from cosim.scenario import load_scenario

    return resolve(load_scenario(path))
