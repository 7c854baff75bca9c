"""The FMI 3.0 importer: model descriptions, and FMU instances addressed by variable name.

Every read of a model description (`read_description`) and every FMI call of the project go
through here; the life-cycle calls use fmpy's `FMU3Slave`, the hot ones (doStep, get/set, FMU
state snapshots) the raw adapter in `raw.py`. Array variables come and go as numpy arrays.
"""

from __future__ import annotations

import ctypes
import math
import shutil
import tempfile
import zipfile
from collections.abc import Mapping
from ctypes import byref
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree

import fmpy
import numpy as np
from fmpy import extract
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave, fmi3Boolean, fmi3Float64, fmi3FMUState
from fmpy.model_description import ModelDescription

from components.errors import FmuCallError, HexapodError, ImporterError, UnknownVariableError
from components.fmi3.raw import PreparedCall, RawFunctions, library_path
from components.fmi3.types import TYPES, UNSUPPORTED_TYPES
from components.fmi3.values import FLOAT32_MAX, ValueBlock, convert

#: The FMI versions this importer instantiates.
SUPPORTED_FMI_VERSION = "3.0"
#: An FMU unpacks into the temp folder once per instance and per worker: bounded, so a crafted archive (a zip
#: bomb) cannot fill the disk. Ours are 1.4 MB (robot) and 0.4 MB (CPG) in 21 and 11 files.
MAX_FMU_UNPACKED_BYTES = 2**30
MAX_FMU_FILES = 10_000


def _unit(variable: object) -> str | None:
    """A Float variable's unit: its own attribute, else its declared type's (FMI 3.0; FMPy keeps them apart)."""
    declared = getattr(variable, "declaredType", None)
    return variable.unit or (getattr(declared, "unit", None) if declared is not None else None)


@dataclass(frozen=True)
class VariableRef:
    """One variable as the model description declares it (its shape with the structural parameters' values)."""

    name: str
    value_reference: int
    type: str                   #: Float64, Int32, Boolean, ... (components/fmi3/types.py)
    causality: str
    variability: str
    shape: tuple[int, ...]      #: () for a scalar, (n,) or (n, m) for arrays (FMI 3.0 <Dimension>s)
    unit: str | None
    start: str | None
    description: str | None = None
    min: float | int | None = None      #: an int for the integer types (exact at 64 bits)
    max: float | int | None = None
    #: an Enumeration's items, name -> value
    items: dict[str, int] | None = None
    #: it belongs to clocks (FMI 3.0 `clocks` attribute): read and set in event mode only
    clocked: bool = False

    @property
    def count(self) -> int:
        """Number of scalar elements."""
        return math.prod(self.shape)       # 1 for a scalar; not np.prod, which costs microseconds per call

    @property
    def is_array(self) -> bool:
        return bool(self.shape)


def read_description(fmu_path: Path | str, validate: bool = True) -> ModelDescription:
    """The model description of an .fmu file (or unpacked folder); `validate` checks it against the schema.

    Raises ImporterError (with fmpy's message) for a file that is not a readable FMU."""
    try:
        description = fmpy.read_model_description(str(fmu_path), validate=validate)
    except Exception as error:  # noqa: BLE001 - fmpy raises bare Exceptions, lxml and zipfile errors
        failure = error
    else:
        _add_unsigned_bounds(fmu_path, description)
        return description
    version = fmi_version(fmu_path)   # an FMU of another FMI version: say that, not what the schema says
    if version is not None and version != SUPPORTED_FMI_VERSION:
        raise ImporterError(f"{fmu_path}: an FMI {version} FMU; this importer runs FMI {SUPPORTED_FMI_VERSION} "
                            "Co-Simulation FMUs only")
    reason = "its model description does not validate" if version else "not a readable FMU"
    raise ImporterError(f"{fmu_path}: {reason}: {' '.join(str(failure).split())}")


def _add_unsigned_bounds(fmu_path: Path | str, description: ModelDescription) -> None:
    """The min and max of UInt8 ... UInt64 variables, which fmpy 0.3 does not read (it reads them for the types
    whose names start with Float or Int), from the model description's own attributes."""
    unsigned = [v for v in description.modelVariables if v.type.startswith("UInt") and v.min is None and v.max is None]
    if not unsigned:
        return
    attributes = {}
    with _description_stream(Path(fmu_path)) as stream:
        for _, element in ElementTree.iterparse(stream):
            if element.tag.startswith("UInt") and element.get("name") is not None:
                attributes[element.get("name")] = (element.get("min"), element.get("max"))
    for variable in unsigned:
        variable.min, variable.max = attributes.get(variable.name, (None, None))


def _description_stream(path: Path):  # noqa: ANN202 - a binary file object
    return (path / "modelDescription.xml").open("rb") if path.is_dir() else zipfile.ZipFile(path).open(
        "modelDescription.xml")


def fmi_version(fmu_path: Path | str) -> str | None:
    """The fmiVersion attribute of an FMU's modelDescription.xml, or None if it cannot be read."""
    try:
        with _description_stream(Path(fmu_path)) as stream:
            _, root = next(ElementTree.iterparse(stream, events=("start",)))
        return root.get("fmiVersion")
    except (OSError, KeyError, zipfile.BadZipFile, ElementTree.ParseError, StopIteration):
        return None


def variable_refs(description: ModelDescription,
                  structural: Mapping[str, int] | None = None) -> dict[str, VariableRef]:
    """name -> VariableRef for every variable of a model description; array sizes from the structural parameters'
    `structural` values (name -> value), else their start values. ImporterError for a dimension without either."""
    by_vr = {v.valueReference: v for v in description.modelVariables}
    refs = {}
    for v in description.modelVariables:
        shape = []
        for d in v.dimensions or []:
            if d.start is not None:
                shape.append(int(d.start))
                continue
            source = d.variable or by_vr.get(d.valueReference)
            if source is None:
                raise ImporterError(f"{v.name}: its <Dimension valueReference=\"{d.valueReference}\"> names no "
                                    "variable")
            value = (structural or {}).get(source.name, source.start)
            if value is None:
                raise ImporterError(f"{v.name}: its size is the structural parameter {source.name}, which has no "
                                    "start value; set it under parameters")
            shape.append(int(value))
        integer = v.type in TYPES and TYPES[v.type].kind == "integer"
        bound = int if integer else float
        items = ({item.name: int(item.value) for item in v.declaredType.items}
                 if v.type == "Enumeration" and v.declaredType is not None else None)
        refs[v.name] = VariableRef(v.name, v.valueReference, v.type, v.causality, v.variability, tuple(shape),
                                   _unit(v) if v.type in ("Float64", "Float32") else None, v.start, v.description,
                                   bound(v.min) if v.min is not None else None,
                                   bound(v.max) if v.max is not None else None, items,
                                   bool(getattr(v, "clocks", None)))
    return refs


def check_importable(description: ModelDescription, where: str) -> None:
    """Raise ImporterError unless the FMU is an FMI 3.0 Co-Simulation FMU with a binary for this platform."""
    if description.fmiVersion != SUPPORTED_FMI_VERSION:
        raise ImporterError(f"{where}: an FMI {description.fmiVersion} FMU; this importer runs FMI "
                            f"{SUPPORTED_FMI_VERSION} Co-Simulation FMUs only")
    if description.coSimulation is None:
        raise ImporterError(f"{where}: the FMU has no Co-Simulation interface")


def check_archive(fmu_path: Path) -> None:
    """ImporterError unless the archive unpacks to at most MAX_FMU_UNPACKED_BYTES in at most MAX_FMU_FILES files.
    The sizes are the archive's own (its central directory): zipfile never unpacks more than an entry declares."""
    try:
        with zipfile.ZipFile(fmu_path) as archive:
            entries = archive.infolist()
    except (OSError, zipfile.BadZipFile) as error:
        raise ImporterError(f"{fmu_path}: not a readable FMU archive ({error})") from None
    unpacked = sum(entry.file_size for entry in entries)
    if len(entries) > MAX_FMU_FILES or unpacked > MAX_FMU_UNPACKED_BYTES:
        raise ImporterError(f"{fmu_path}: unpacks to {unpacked / 2**20:.0f} MiB in {len(entries)} files; an FMU may "
                            f"unpack to at most {MAX_FMU_UNPACKED_BYTES // 2**20} MiB in {MAX_FMU_FILES} files (it "
                            "is unpacked once per instance and per worker)")


def unexchangeable(ref: VariableRef) -> str | None:
    """Why the importer cannot get and set `ref` outside event mode (Clock, an unknown type, a clocked variable),
    or None if it can."""
    if ref.type not in TYPES:
        return f"{ref.type} variables are not supported ({UNSUPPORTED_TYPES.get(ref.type, 'FMI 3.0 has no such type')})"
    if ref.clocked:
        return ("a clocked variable is not supported (it is read and set in event mode, which this importer does not "
                "enter)")
    return None


def check_exchangeable(ref: VariableRef, instance: str, fmu: Path | str | None = None) -> None:
    """ImporterError naming the instance (and FMU file), the variable and the feature (`unexchangeable`)."""
    reason = unexchangeable(ref)
    if reason:
        raise ImporterError(f"{instance}.{ref.name}" + (f" ({Path(fmu).name})" if fmu else "") + f": {reason}")


class FmuInstance:
    """An instantiated FMU. `get`/`set` by name; raises FmuCallError with the FMU's log messages.

    `time_s` is the FMU's time: set by `initialize` and by each `do_step_to` (callers compute the
    communication points on their grid, t0 + n h, and never accumulate)."""

    def __init__(self, fmu_path: Path | str, instance_name: str | None = None, logging_on: bool = False,
                 validate: bool = True) -> None:
        self.path = Path(fmu_path)
        self.description = read_description(self.path, validate)
        check_importable(self.description, str(self.path))
        self.refs = variable_refs(self.description)
        identifier = self.description.coSimulation.modelIdentifier
        self.name = instance_name or identifier
        self.messages: list[str] = []
        self._slave: FMU3Slave | None = None
        self._unzip_dir = tempfile.mkdtemp(prefix=f"fmu-{self.name}-")
        try:
            check_archive(self.path)
            extract(str(self.path), self._unzip_dir)
            self._slave = FMU3Slave(guid=self.description.instantiationToken, unzipDirectory=self._unzip_dir,
                                    modelIdentifier=identifier, instanceName=self.name)
            self._slave.instantiate(loggingOn=logging_on, logMessage=self._log_callback)
            self._raw = RawFunctions.load(library_path(self._unzip_dir, identifier, fmpy.platform_tuple),
                                          self._slave.component)
        except Exception as error:
            self._release()
            if isinstance(error, ImporterError):
                raise
            # fmpy raises a bare Exception when the library is missing or the FMU returns NULL
            detail = [*self.messages, str(error)] if not self.messages else list(self.messages)
            raise FmuCallError(self.name, "fmi3InstantiateCoSimulation", 3, None, detail) from None
        except BaseException:           # Ctrl-C or SIGTERM while unpacking: the folder goes too
            self._release()
            raise
        self.time_s = 0.0
        self._blocks: dict[str, ValueBlock] = {}
        self._structural: dict[str, object] = {}
        self._snapshot = fmi3FMUState()
        self._snapshot_time_s = 0.0
        self._take_snapshot = self._raw.get_state_call(self._snapshot)
        self._restore_snapshot = self._raw.set_state_call(self._snapshot)
        self._step_out = (fmi3Boolean(), fmi3Boolean(), fmi3Boolean(), fmi3Float64())
        self._step_refs = tuple(byref(x) for x in self._step_out)

    # ------------------------------------------------------------------ plumbing

    def _log_callback(self, environment, status, category, message) -> None:  # noqa: ANN001 - ctypes
        self.messages.append(f"[{category.decode() if category else ''}] {message.decode() if message else ''}")
        del self.messages[:-50]

    def _check(self, function: str, status: int) -> None:
        """Raise FmuCallError for Discard, Error, Fatal (the raw calls return the status)."""
        if status > 1:
            raise FmuCallError(self.name, function, status, self.time_s, list(self.messages))

    def call(self, prepared: PreparedCall) -> None:
        """Make a prepared raw call (get, set, state) of this instance; FmuCallError unless OK or Warning."""
        self.messages.clear()
        status = prepared()
        if status > 1:
            raise FmuCallError(self.name, prepared.name, status, self.time_s, list(self.messages))

    def _call(self, function: str, thunk):  # noqa: ANN001, ANN202 - small internal helper
        self.messages.clear()
        try:
            return thunk()
        except FMICallException as error:
            raise FmuCallError(self.name, function, error.status, self.time_s, list(self.messages)) from None

    def ref(self, name: str) -> VariableRef:
        """The declaration of variable `name` (UnknownVariableError if there is none)."""
        try:
            return self.refs[name]
        except KeyError:
            raise UnknownVariableError(self.name, name, list(self.refs)) from None

    @property
    def model_identifier(self) -> str:
        return self.description.coSimulation.modelIdentifier

    # ------------------------------------------------------------------ life cycle

    @property
    def raw(self) -> RawFunctions:
        """The raw calls of this instance (for readers that prepare their own)."""
        return self._raw

    def initialize(self, start_time_s: float = 0.0, parameters: dict[str, object] | None = None,
                   stop_time_s: float | None = None) -> None:
        """Set the structural parameters among `parameters` (name -> value) in configuration mode, then enter
        initialization (with the stop time, if given: the FMU may refuse to step past it), set the others, exit
        initialization."""
        parameters = parameters or {}
        structural = {n: v for n, v in parameters.items() if self.ref(n).causality == "structuralParameter"}
        if structural:
            self.configure(structural)
        self._call("fmi3EnterInitializationMode",
                   lambda: self._slave.enterInitializationMode(startTime=start_time_s, stopTime=stop_time_s))
        self.time_s = start_time_s
        for name, value in parameters.items():
            if name not in structural:
                self._set_naming(name, value)
        self._call("fmi3ExitInitializationMode", self._slave.exitInitializationMode)

    def configure(self, structural: Mapping[str, object]) -> None:
        """Set structural parameters (name -> value) in FMI 3.0's configuration mode, entered from the
        instantiated state; the arrays they size take their new shapes here."""
        self._call("fmi3EnterConfigurationMode", self._slave.enterConfigurationMode)
        for name, value in structural.items():
            self._set_naming(name, value)
        self._call("fmi3ExitConfigurationMode", self._slave.exitConfigurationMode)
        # the values as set (not read back: an FMU may refuse gets in the instantiated state)
        values = {name: self.convert(name, value)[0] for name in structural}
        self.refs = variable_refs(self.description, {**self._structural, **values})
        self._structural.update(values)
        self._blocks.clear()

    def _set_naming(self, name: str, value: object) -> None:
        try:
            self.set(name, value)
        except FmuCallError as error:
            error.variable = name
            raise

    def do_step_to(self, time_s: float, no_set_state_prior: bool = True) -> None:
        """Advance to exactly time_s (the caller computes it as t0 + n h).

        `no_set_state_prior`: the caller promises not to restore a state from before this step
        (FMI's noSetFMUStatePriorToCurrentPoint); pass False when a rollback or reset may go back."""
        self.messages.clear()
        self._check("fmi3DoStep", self._raw.do_step(self.time_s, time_s - self.time_s, no_set_state_prior,
                                                    self._step_refs))
        self.time_s = time_s

    def reset(self) -> None:
        """fmi3Reset: back to the state after instantiation (call `initialize` next)."""
        self._call("fmi3Reset", self._slave.reset)
        self.time_s = 0.0

    def _release(self) -> None:
        """Free the instance (if any) and delete the unpacked FMU; never raises."""
        slave, self._slave = self._slave, None
        if slave is not None and getattr(slave, "component", None):
            try:
                if getattr(self, "_snapshot", None):
                    slave.freeFMUState(self._snapshot)
                slave.freeInstance()
            except Exception:  # noqa: BLE001, S110 - freeing is best effort on every path out
                pass
        raw = getattr(self, "_raw", None)
        if raw is not None:
            raw.release()
        shutil.rmtree(self._unzip_dir, ignore_errors=True)

    def close(self) -> None:
        """Terminate (if possible), free the instance and delete the unpacked FMU; safe to call twice."""
        if self._slave is None:
            return
        try:
            self._slave.terminate()
        except FMICallException:
            pass
        self._release()

    def __enter__(self) -> FmuInstance:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ values

    def _block(self, name: str) -> ValueBlock:
        """One variable's buffers and its prepared get and set, made once."""
        if name not in self._blocks:
            ref = self.ref(name)
            check_exchangeable(ref, self.name, self.path)
            self._blocks[name] = ValueBlock(self._raw, ref.type, (ref.value_reference,), ref.count)
        return self._blocks[name]

    def get(self, name: str) -> np.ndarray | float | int | bool | str | bytes:
        """Value of one variable: a scalar (float, int, bool, str or bytes), or a flat numpy array for an array
        variable (of objects for String and Binary)."""
        ref = self.ref(name)
        block = self._block(name)
        self.call(block.get)
        values = block.values().copy()
        if ref.is_array:
            return values
        return values[0] if values.dtype == object else values[0].item()

    def convert(self, name: str, value: object) -> list[object] | np.ndarray:
        """`value` (a scalar or an array-like of the variable's size) as the flat values of `name`; HexapodError
        saying why its type cannot hold them (its min and max are the FMU's to check, FMI 3.0)."""
        ref = self.ref(name)
        check_exchangeable(ref, self.name, self.path)
        fmi = TYPES[ref.type]
        if fmi.kind == "float" and isinstance(value, np.ndarray) and value.dtype.kind in "iuf":   # no per-element work
            flat = value.astype(np.float64).ravel()
            if flat.size != ref.count:
                raise HexapodError(f"{self.name}.{name} holds {ref.count} values, got {flat.size}")
            if fmi.name == "Float32" and np.any(np.isfinite(flat) & (np.abs(flat) > FLOAT32_MAX)):
                raise HexapodError(f"{self.name}.{name}: a value does not fit Float32")
            return flat
        flat = list(value.ravel()) if isinstance(value, np.ndarray) else (
            list(value) if isinstance(value, list | tuple) else [value])
        if len(flat) != ref.count:
            raise HexapodError(f"{self.name}.{name} holds {ref.count} values, got {len(flat)}")
        try:
            return [convert(fmi, v, f"{self.name}.{name}" + (f"[{i}]" if ref.is_array else ""), ref.items)
                    for i, v in enumerate(flat)]
        except ValueError as error:
            raise HexapodError(str(error)) from None

    def set(self, name: str, value: object) -> None:
        """Set one variable from a scalar or an array-like of its size (checked against what its type holds)."""
        block = self._blocks.get(name) or self._block(name)
        if block.count == 1 and type(value) in (float, np.float64) and block.type.name == "Float64":   # the common case
            block.buffer[0] = value
        else:
            block.put(self.convert(name, value))
        self.call(block.set)

    def get_buffer(self, name: str) -> ctypes.Array:
        """Read one numeric or Boolean variable into its ctypes buffer and return that buffer (no copy; reused
        next call)."""
        block = self._block(name)
        self.call(block.get)
        return block.buffer

    def getter(self, name: str) -> tuple[PreparedCall, ValueBlock]:
        """A prepared get of variable `name` into its reused buffers, and those buffers (`call` it)."""
        block = self._block(name)
        return block.get, block

    def setter(self, name: str, values: ValueBlock | ctypes.Array) -> PreparedCall:
        """A prepared set of variable `name` from `values` read at each call: another FMU's getter block (a
        connection, of the same type and size), or a ctypes array of a numeric type. `call(setter)` sets it
        without converting anything."""
        block = self._block(name)
        source = values if isinstance(values, ValueBlock) else None
        buffer = source.buffer if source else values
        if buffer is block.buffer:
            return block.set
        type_name = source.type.name if source else None
        if (source and (source.type.function != block.type.function or source.count != block.count)) or (
                not source and (len(buffer) != block.count or buffer._type_ is not block.type.ctype)):
            got = f"{source.count} {type_name}" if source else f"{len(buffer)} {buffer._type_.__name__}"
            raise HexapodError(f"{self.name}.{name} holds {block.count} {block.type.name} values, got a buffer of "
                               f"{got}")
        if block.type.kind == "string":
            return self._raw.string_call("Set", block.vrs, buffer)
        if block.type.kind == "binary":
            return self._raw.binary_call("Set", block.vrs, source.sizes, buffer)
        return self._raw.values_call("Set", block.type.name, block.vrs, buffer)

    def reader(self, names: list[str]) -> VariableReader:
        """A reader of all `names` with one get call per variable type (fast, for logging and recording)."""
        return VariableReader(self, names)

    # ------------------------------------------------------------------ FMU state

    def get_state(self) -> bytes:
        """The FMU state, serialized (with the time it belongs to kept by the caller)."""
        state = self._call("fmi3GetFMUState", self._slave.getFMUState)
        try:
            return bytes(self._call("fmi3SerializeFMUState", lambda: self._slave.serializeFMUState(state)))
        finally:
            self._slave.freeFMUState(state)

    def set_state(self, serialized: bytes, time_s: float) -> None:
        state = self._call("fmi3DeserializeFMUState", lambda: self._slave.deserializeFMUState(serialized))
        try:
            self._call("fmi3SetFMUState", lambda: self._slave.setFMUState(state))
        finally:
            self._slave.freeFMUState(state)
        self.time_s = time_s

    def snapshot(self) -> None:
        """Keep the current FMU state inside the FMU (memory reused between calls), for `rollback`."""
        self.call(self._take_snapshot)
        self._snapshot_time_s = self.time_s

    def rollback(self) -> None:
        """Return to the last `snapshot`."""
        if not self._snapshot:
            raise HexapodError(f"{self.name}: rollback without a snapshot")
        self.call(self._restore_snapshot)
        self.time_s = self._snapshot_time_s


class VariableReader:
    """Reads a fixed set of variables of one FMU with one get call per type into reused buffers.

    After `read()`, `views[name]` is a flat numpy view of that variable's values and `blocks` the per-type flat
    arrays (views point into them; both are overwritten by the next read): of the type's dtype for numbers and
    Booleans, of str or bytes objects for String and Binary."""

    def __init__(self, instance: FmuInstance, names: list[str]) -> None:
        self.instance = instance
        self.names = list(names)
        groups: dict[str, list[str]] = {}
        for name in self.names:
            ref = instance.ref(name)
            check_exchangeable(ref, instance.name, instance.path)
            groups.setdefault(TYPES[ref.type].function, []).append(name)   # Enumeration shares Int64's call
        #: each block's get, and the block if its values are decoded from the FMU's pointers (String, Binary),
        #: which must happen before the next call to the FMU (FMI 3.0: the pointers may be freed by it)
        self._calls: list[tuple[PreparedCall, ValueBlock | None]] = []
        self.blocks: list[np.ndarray] = []
        self.views: dict[str, np.ndarray] = {}
        #: name -> (block index, start, stop)
        self.layout: dict[str, tuple[int, int, int]] = {}
        for index, members in enumerate(groups.values()):
            refs = [instance.ref(n) for n in members]
            block = ValueBlock(instance.raw, refs[0].type, [r.value_reference for r in refs],
                               sum(r.count for r in refs))
            self._calls.append((block.get, block if block.decodes else None))
            self.blocks.append(block.view)
            start = 0
            for name, ref in zip(members, refs, strict=True):
                self.layout[name] = (index, start, start + ref.count)
                self.views[name] = block.view[start:start + ref.count]
                start += ref.count

    def read(self) -> None:
        call = self.instance.call
        for prepared, decoded in self._calls:
            call(prepared)
            if decoded is not None:
                decoded.values()
