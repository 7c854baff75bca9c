"""Scenario files (TOML) parsed into typed, validated objects; every mistake names file, key and expectation.

The format is documented in docs/scenarios.md; scenarios/tripod_flat.toml is a commented example.
Parsing (`load_scenario`) checks the file on its own; `resolve` (system.py) checks it against the
FMUs' model descriptions and the component registry (variables, causalities, types, units,
ranges, presets, log channels).
"""

from __future__ import annotations

import difflib
import math
import re
import tomllib
import unicodedata
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import tomli_w

from components.errors import ScenarioError

Algorithm = Literal["jacobi", "gauss-seidel"]
ALGORITHMS: tuple[str, ...] = ("jacobi", "gauss-seidel")
COMPRESSIONS: tuple[str, ...] = ("lz4", "zstd", "none")
#: a start value in a scenario: a number, bool or string, or a list of one kind of them
Value = float | int | bool | str | list[float] | list[int] | list[bool] | list[str]
_MISSING = object()

#: Upper bound on the communication steps of one run. A step of the hexapod costs about 0.1 ms of
#: wall time, so 10^8 steps are about three hours; a longer run is a mistake in `step` or `stop`
#: more often than an intention (split it into several runs if it is one).
MAX_COMMUNICATION_STEPS = 100_000_000
#: Largest communication step: 10^4 of the robot's 1 ms sub-steps in one doStep (about 0.13 s of wall time at the
#: committed bench's 13.1 us a sub-step), during which Ctrl-C waits.
MAX_STEP_S = 10.0
#: Upper bound on |start| and stop - start (s): beyond it the time grid t0 + n h loses the
#: microsecond resolution of a communication point in double precision (2^53 ulp ~ 1e-16 relative).
MAX_TIME_S = 1.0e9
#: Smallest communication step (s): below it the FMUs' internal sub-steps and the grid's 1e-9 relative
#: rounding tolerance no longer hold.
MIN_STEP_S = 1.0e-6
#: Components' names of fixed meaning in `[components.X]`; any other string key is a preset (resolve checks it).
COMPONENT_KEYS = ("fmu", "parameters", "inputs", "validate")
_INDEX = re.compile(r"^[0-9]+$")


@dataclass(frozen=True)
class Experiment:
    """The time grid and the master algorithm."""

    start_s: float = 0.0                  #: first communication point
    stop_s: float = 10.0                  #: last communication point (a whole number of steps after start)
    step_s: float = 0.01                  #: communication step h; points are start + n h
    algorithm: Algorithm = "gauss-seidel"  #: jacobi or gauss-seidel (master.py)
    max_step_halvings: int = 4            #: on Discard the step is retried in halves, at most this deep

    @property
    def n_steps(self) -> int:
        """Communication steps from start to stop."""
        return round((self.stop_s - self.start_s) / self.step_s)


@dataclass(frozen=True)
class ComponentConfig:
    """One FMU instance of the scenario."""

    name: str                                                    #: the instance name (the TOML table's key)
    fmu: str                                                     #: a registry component (built on demand) or a path
    parameters: dict[str, Value] = field(default_factory=dict)   #: parameter values, set in initialization
    inputs: dict[str, Value] = field(default_factory=dict)       #: input start values
    #: registry presets: key -> value (e.g. terrain -> "soft_sand", course -> a list of tables); explicit
    #: parameters override them
    presets: dict[str, Any] = field(default_factory=dict)
    #: check the model description against the FMI schema (false runs a non-conforming FMU, with a warning)
    validate: bool = True


@dataclass(frozen=True)
class Endpoint:
    """One side of a connection."""

    component: str             #: instance name
    variable: str              #: the FMU variable's name
    index: int | None = None   #: one element of an array variable (from 0), or None for the whole variable

    def __str__(self) -> str:
        return f"{self.component}.{self.variable}" + (f"[{self.index}]" if self.index is not None else "")


@dataclass(frozen=True)
class Connection:
    """An output (source) feeding an input (target), exchanged at every communication point."""

    source: Endpoint           #: an output
    target: Endpoint           #: an input


@dataclass(frozen=True)
class LoggingConfig:
    """What `hexapod run` writes to its MCAP log."""

    enabled: bool = True                      #: false: `hexapod run` writes no log
    channels: tuple[str, ...] | None = None   #: channel groups to log (None: every one the components have)
    decimation: int = 2                       #: log every n-th communication point (50 Hz at 10 ms)
    transforms_decimation: int = 2            #: derived topics (/tf) every n-th logged point (25 Hz)
    directory: str = "logs"                   #: where default log names go, relative to the working directory
    compression: str = "lz4"                  #: MCAP chunk compression: lz4 (fast), zstd (smaller), none


@dataclass(frozen=True)
class Scenario:
    """A parsed scenario file (not yet checked against its FMUs: see system.resolve)."""

    name: str                                  #: used in log names and metadata
    path: Path                                 #: the file it came from (relative paths are relative to it)
    text: str                                  #: the whole file, stored in the log's metadata
    description: str                           #: free text
    seed: int                                  #: recorded in the log; drives the learning's randomness
    experiment: Experiment                     #: the time grid and the master algorithm
    components: tuple[ComponentConfig, ...]    #: the FMU instances, in declaration order
    connections: tuple[Connection, ...]        #: output -> input, exchanged at every communication point
    logging: LoggingConfig                     #: what `hexapod run` logs
    #: the [learning] table as written (checked by learning.config when training)
    learning: dict[str, Any] = field(default_factory=dict)


# ---------------------------------------------------------------------------- reading tables


class TomlTable:
    """A TOML table being read: tracks the key path, checks types, rejects keys nobody asked for."""

    def __init__(self, data: dict[str, Any], path: str, key_path: str = "") -> None:
        self.data, self.path, self.key_path = data, path, key_path
        self.used: set[str] = set()

    def key(self, name: str) -> str:
        return f"{self.key_path}.{name}" if self.key_path else name

    def error(self, name: str, message: str) -> ScenarioError:
        return ScenarioError(self.path, self.key(name), message)

    def take(self, name: str, kind: type | tuple[type, ...], default: Any = _MISSING,
             check: Callable[[Any], str | None] | None = None) -> Any:
        """The value at `name`, of type `kind`; `check` returns an error text or None."""
        self.used.add(name)
        if name not in self.data:
            if default is _MISSING:
                raise self.error(name, f"is missing (expected {_kind_name(kind)})")
            return default
        value = self.data[name]
        if not _is_kind(value, kind):
            raise self.error(name, f"expected {_kind_name(kind)}, got {type(value).__name__} {_short(value)}")
        if isinstance(value, int) and not isinstance(value, bool) and float in _as_tuple(kind) \
                and int not in _as_tuple(kind):
            value = _as_float(value, self, name)
        message = check(value) if check else None
        if message:
            raise self.error(name, message)
        return value

    def table(self, name: str, required: bool = False) -> TomlTable:
        raw = self.take(name, dict, _MISSING if required else {})
        return TomlTable(raw, self.path, self.key(name))

    def done(self) -> None:
        unknown = sorted(set(self.data) - self.used)
        if unknown:
            expected = ", ".join(sorted(self.used)) or "none"
            raise self.error(unknown[0], f"unknown key{_suggest(unknown[0], self.used)}; expected one of: {expected}")


def _as_float(value: int, table: TomlTable, name: str) -> float:
    try:
        return float(value)
    except OverflowError:
        raise table.error(name, f"{_short(value)} is too large for a number") from None


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _as_tuple(kind: type | tuple[type, ...]) -> tuple[type, ...]:
    return kind if isinstance(kind, tuple) else (kind,)


def _is_kind(value: Any, kind: type | tuple[type, ...]) -> bool:
    kinds = _as_tuple(kind)
    if isinstance(value, bool):
        return bool in kinds
    if isinstance(value, int) and float in kinds:
        return True
    return isinstance(value, kinds)


def _kind_name(kind: type | tuple[type, ...]) -> str:
    names = {float: "a number", int: "an integer", bool: "true or false", str: "a string", dict: "a table",
             list: "an array"}
    return " or ".join(names.get(k, k.__name__) for k in _as_tuple(kind))


def _suggest(name: str, known: set[str] | list[str] | tuple[str, ...]) -> str:
    close = difflib.get_close_matches(name, list(known), n=1)
    return f" '{name}' (did you mean '{close[0]}'?)" if close else f" '{name}'"


#: Unicode categories refused in names: controls (incl. DEL), format characters (zero-width, bidirectional
#: overrides), line and paragraph separators, surrogates, private use, unassigned.
NOT_IN_NAMES = {"Cc", "Cf", "Zl", "Zp", "Cs", "Co", "Cn"}
#: A log's name is <scenario>-<UTC time>[-<attempt>].mcap: 255 bytes (ext4, APFS) less about 30.
MAX_NAME_BYTES = 200


def _file_name(value: str) -> str | None:
    """Why `value` cannot be part of a log's file name, or None."""
    if not value.strip() or value in (".", ".."):
        return "must be a non-empty name"
    if any(c in value for c in "/\\") or any(unicodedata.category(c) in NOT_IN_NAMES for c in value):
        return (f"{value!r} is used in log file names: no path separators, and only printable characters (no "
                "control, format, line or paragraph separator characters such as DEL, U+200B or U+202E)")
    if len(value.encode()) > MAX_NAME_BYTES:
        return (f"is {len(value.encode())} bytes of UTF-8; it is used in log file names, which take at most "
                f"{MAX_NAME_BYTES} (the file system's 255 less the time stamp)")
    return None


def _positive(value: float) -> str | None:
    return None if value > 0 and math.isfinite(value) else f"must be a positive number, got {value}"


def non_finite_keys(data: Any, key_path: str = "") -> str | None:
    """The key path of the first nan or inf anywhere in parsed TOML, or None (depth first, without recursion:
    the nesting is the file's to choose)."""
    pending: list[tuple[str, Any]] = [(key_path, data)]
    while pending:
        key, value = pending.pop()
        if isinstance(value, float) and not math.isfinite(value):
            return key
        if isinstance(value, dict):
            children = [(f"{key}.{k}" if key else str(k), v) for k, v in value.items()]
        elif isinstance(value, list):
            children = [(f"{key}[{i}]", v) for i, v in enumerate(value)]
        else:
            continue
        pending.extend(reversed(children))
    return None


# ---------------------------------------------------------------------------- parsing


def parse_endpoint(text: str, table: TomlTable, key: str) -> Endpoint:
    """'component.variable' or 'component.variable[i]'. The variable is everything after the first dot, so FMI
    names such as `body.frame_a.r` or `der(x)` work; resolve reads `x[1]` as the scalar variable named `x[1]` when
    the FMU has that and no array `x` (a scalarised FMU's naming)."""
    component, dot, rest = text.partition(".")
    index: int | None = None
    variable = rest
    if rest.endswith("]") and "[" in rest:
        variable, _, number = rest[:-1].rpartition("[")
        if not _INDEX.match(number):
            raise table.error(key, f"'{text}': the index must be a non-negative integer (digits 0-9)")
        index = int(number)
    if not dot or not component or not variable or not variable.isprintable():
        raise table.error(key, f"'{text}' is not of the form component.variable or component.variable[i]")
    return Endpoint(component, variable, index)


def _values(table: TomlTable) -> dict[str, Value]:
    """Start values: numbers, booleans or strings (a String, an Enumeration's item name, a Binary's hexadecimal
    digits), or a non-empty array of one of these kinds; resolve checks each against its variable's type."""
    values = {}
    for name in list(table.data):
        value = table.take(name, (float, int, bool, str, list))
        if isinstance(value, list):
            if not value:
                raise table.error(name, "an array must not be empty")
            if not all(_is_kind(v, (float, int, bool, str)) for v in value):
                raise table.error(name, "an array must hold numbers, booleans or strings only")
            if len({_value_kind(v) for v in value}) > 1:
                raise table.error(name, "an array must hold one kind of value: numbers, booleans or strings")
            value = [_number(v, table, name) if _value_kind(v) == "number" else v for v in value]
        elif _value_kind(value) == "number":
            value = _number(value, table, name)
        values[name] = value
    return values


def _value_kind(value: object) -> str:
    return "boolean" if isinstance(value, bool) else "string" if isinstance(value, str) else "number"


def _number(value: int | float, table: TomlTable, name: str) -> int | float:
    """Integers stay integers, exact (they may set any integer type, UInt64 too); a float is checked for being
    finite."""
    if isinstance(value, int) and not -(2**63) <= value < 2**64:
        raise table.error(name, f"{_short(value)} does not fit a 64-bit integer")
    if isinstance(value, float) and not math.isfinite(value):
        raise table.error(name, f"must be finite, got {value}")
    return value


def _component(name: str, table: TomlTable) -> ComponentConfig:
    fmu = table.take("fmu", str, check=lambda v: None if v.strip() else "must not be empty")
    validate = table.take("validate", bool, True)
    parameters = _values(table.table("parameters"))
    inputs = _values(table.table("inputs"))
    presets = {key: table.take(key, (str, float, int, bool, list, dict)) for key in list(table.data)
               if key not in COMPONENT_KEYS}     # checked against the component's registry entry by resolve
    table.done()
    return ComponentConfig(name, fmu, parameters, inputs, presets, validate)


def _finite(value: float) -> str | None:
    return None if math.isfinite(value) else f"must be finite, got {value}"


def _experiment(table: TomlTable) -> Experiment:
    start = table.take("start", float, 0.0, lambda v: _finite(v) or (
        None if abs(v) <= MAX_TIME_S else f"must be within +-{MAX_TIME_S:g} s"))
    stop = table.take("stop", float, check=lambda v: _finite(v) or (
        None if v > start else f"must be after start ({start} s)") or (
        None if v - start <= MAX_TIME_S else f"stop - start must be at most {MAX_TIME_S:g} s"))
    step = table.take("step", float, 0.01, lambda v: _positive(v) or (
        None if v >= MIN_STEP_S else f"must be at least {MIN_STEP_S:g} s") or (
        None if v <= MAX_STEP_S else f"must be at most {MAX_STEP_S:g} s (one step is one doStep of every FMU: "
                                     "the robot's 1 ms sub-steps run inside it, and Ctrl-C waits for it to end)"))
    algorithm = table.take("algorithm", str, "gauss-seidel",
                           lambda v: None if v in ALGORITHMS else f"must be one of {', '.join(ALGORITHMS)}")
    halvings = table.take("max_step_halvings", int, 4,
                          lambda v: None if 0 <= v <= 20 else "must be between 0 and 20")
    table.done()
    n = (stop - start) / step
    if n > MAX_COMMUNICATION_STEPS:
        raise table.error("step", f"(stop - start) / step = {n:.3g} communication steps; at most "
                                  f"{MAX_COMMUNICATION_STEPS:.0e} are allowed (hours of wall time per 10^8 steps; "
                                  "split the run or raise step)")
    if abs(n - round(n)) > 1e-9 * max(1.0, n):
        raise table.error("step", f"(stop - start) / step = {n:g} must be a whole number of steps")
    return Experiment(start, stop, step, algorithm, halvings)


def _decimation(value: int) -> str | None:
    return None if 1 <= value <= MAX_COMMUNICATION_STEPS else f"must be from 1 to {MAX_COMMUNICATION_STEPS:.0e}"


def _logging(table: TomlTable) -> LoggingConfig:
    enabled = table.take("enabled", bool, True)

    def strings(values: list) -> str | None:
        return None if all(isinstance(v, str) for v in values) else "must be an array of channel names (strings)"

    channels = table.take("channels", list, None, strings)
    decimation = table.take("decimation", int, LoggingConfig.decimation, _decimation)
    transforms = table.take("transforms_decimation", int, LoggingConfig.transforms_decimation, _decimation)
    directory = table.take("directory", str, "logs", lambda v: None if v.strip() else "must not be empty")
    compression = table.take("compression", str, "lz4",
                             lambda v: None if v in COMPRESSIONS else f"must be one of {', '.join(COMPRESSIONS)}")
    table.done()
    return LoggingConfig(enabled, tuple(channels) if channels is not None else None, decimation, transforms,
                         directory, compression)


def parse_scenario(text: str, path: str = "<scenario>") -> Scenario:
    """Parse scenario text; raises ScenarioError naming the key path of the first mistake."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ScenarioError(path, "", f"not valid TOML: {error}") from None
    except RecursionError:
        raise ScenarioError(path, "", "nests arrays or tables too deeply for the TOML reader (hundreds of "
                                      "levels); a scenario needs three or four") from None
    non_finite = non_finite_keys(data)
    if non_finite is not None:
        raise ScenarioError(path, non_finite, "must be a finite number (nan and inf are not allowed)")
    root = TomlTable(data, path)
    name = root.take("name", str, Path(path).stem, _file_name)
    description = root.take("description", str, "")
    seed = root.take("seed", int, 0, lambda v: None if 0 <= v < 2**63 else "must be an integer from 0 to 2^63 - 1")
    experiment = _experiment(root.table("experiment", required=True))
    components_table = root.table("components", required=True)
    components = []
    for component_name in list(components_table.data):
        if not (component_name.isidentifier() and component_name.isascii()):
            raise components_table.error(component_name, "a component name must be an identifier (ASCII letters, "
                                                         "digits, _)")
        components.append(_component(component_name, components_table.table(component_name, required=True)))
    components_table.done()
    if not components:
        raise root.error("components", "needs at least one component")
    connections = _connections(root, {c.name for c in components})
    logging = _logging(root.table("logging"))
    if logging.enabled and experiment.start_s < 0:
        raise ScenarioError(path, "experiment.start", f"is {experiment.start_s} s, but a logged run must start at "
                                                      "or after 0 s (MCAP log times are unsigned nanoseconds); "
                                                      "start at 0 or set [logging] enabled = false")
    learning = root.take("learning", dict, {})
    root.done()
    return Scenario(name, Path(path), text, description, seed, experiment, tuple(components), tuple(connections),
                    logging, learning)


def _connections(root: TomlTable, component_names: set[str]) -> list[Connection]:
    connections = []
    for i, item in enumerate(root.take("connections", list, [])):
        if not isinstance(item, dict):
            raise root.error(f"connections[{i}]", "expected a table with 'from' and 'to'")
        table = TomlTable(item, root.path, f"connections[{i}]")
        source = parse_endpoint(table.take("from", str), table, "from")
        target = parse_endpoint(table.take("to", str), table, "to")
        table.done()
        for key, endpoint in (("from", source), ("to", target)):
            if endpoint.component not in component_names:
                raise table.error(key, f"unknown component{_suggest(endpoint.component, component_names)}; "
                                       f"the scenario has: {', '.join(sorted(component_names))}")
        connections.append(Connection(source, target))
    return connections


#: Largest scenario file read: a judgement bound, about 370 times the largest shipped scenario (2.9 kB).
MAX_SCENARIO_BYTES = 2**20


def load_scenario(path: Path | str) -> Scenario:
    """Read and parse a scenario file (UTF-8 TOML)."""
    path = Path(path)
    try:
        if path.exists() and not path.is_dir() and not path.is_file():     # a FIFO would block the read for ever
            raise ScenarioError(str(path), "", "is not a regular file (a pipe, device or socket); a scenario is a "
                                               "TOML file")
        if path.is_file() and path.stat().st_size > MAX_SCENARIO_BYTES:
            raise ScenarioError(str(path), "", f"is {path.stat().st_size} bytes; a scenario is a small text file "
                                               f"(at most {MAX_SCENARIO_BYTES // 2**20} MiB)")
        raw = path.read_bytes()
    except FileNotFoundError:
        raise ScenarioError(str(path), "", "no such file") from None
    except IsADirectoryError:
        raise ScenarioError(str(path), "", "is a directory, not a scenario file") from None
    except OSError as error:
        raise ScenarioError(str(path), "", f"cannot be read: {error.strerror}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as error:
        bad = raw[error.start:error.start + 1]
        raise ScenarioError(str(path), "", f"is not UTF-8 text (byte {error.start} is {bad!r}); a scenario is a "
                                           "TOML file") from None
    return parse_scenario(text, str(path))


#: A value of `scenario_variant` that removes its key.
REMOVE = object()


def scenario_variant(base: Scenario, changes: Mapping[str, Any], name: str | None = None) -> Scenario:
    """`base` with `changes` applied and parsed again: dotted key paths -> new values (`REMOVE` deletes the
    key), e.g. {"learning.episode_steps": 20, "components.robot.parameters.sub_step": 0.002}. Missing tables
    on the way are created; a key nobody reads (a renamed or misspelt one) is refused by the same checks as in a
    file (here for the scenario's own keys, by `resolve` for FMU variables and presets, by the learning config
    for `[learning]`). The variant keeps the base's path (relative paths stay relative to it); its text, stored
    in logs and checkpoints, is the changed TOML with a comment naming the base and the changes."""
    data = tomllib.loads(base.text)
    for key_path, value in changes.items():
        *tables, leaf = _key_parts(key_path, base)
        table = data
        for i, part in enumerate(tables):
            table = table.setdefault(part, {})
            if not isinstance(table, dict):
                raise ScenarioError(str(base.path), ".".join(tables[:i + 1]), f"is not a table; cannot set {key_path}")
        if value is REMOVE:
            if leaf not in table:
                raise ScenarioError(str(base.path), key_path, "cannot be removed: the scenario does not set it")
            del table[leaf]
        else:
            table[leaf] = value           # the data is the base text's own parse: nothing is shared
    if name is not None:
        data["name"] = name
    described = ", ".join(f"{k} = {'(removed)' if v is REMOVE else _short(v)}" for k, v in changes.items())
    header = (f"# variant of {base.path}" + (f": {described}" if described else "")).replace("\n", " ")
    try:
        text = header + "\n" + tomli_w.dumps(data)
    except (TypeError, ValueError) as error:
        raise ScenarioError(str(base.path), "", f"the variant cannot be written as TOML ({error})") from None
    return parse_scenario(text, str(base.path))


def _key_parts(key_path: str, base: Scenario) -> list[str]:
    parts = key_path.split(".")
    if not key_path or any(not part for part in parts):
        raise ScenarioError(str(base.path), key_path, "is not a dotted key path (e.g. experiment.stop)")
    return parts
