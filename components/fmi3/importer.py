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
from ctypes import byref
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree

import fmpy
import numpy as np
from fmpy import extract
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave, fmi3Boolean, fmi3Float64, fmi3FMUState, fmi3ValueReference
from fmpy.model_description import ModelDescription

from components.errors import FmuCallError, HexapodError, ImporterError, UnknownVariableError
from components.fmi3.raw import VALUE_TYPES, PreparedCall, RawFunctions, library_path

#: The FMI versions this importer instantiates.
SUPPORTED_FMI_VERSION = "3.0"
#: An FMU unpacks into the temp folder once per instance and per worker: bounded, so a crafted archive (a zip
#: bomb) cannot fill the disk. Ours are 1.4 MB (robot) and 0.4 MB (CPG) in 21 and 11 files.
MAX_FMU_UNPACKED_BYTES = 2**30
MAX_FMU_FILES = 10_000


@dataclass(frozen=True)
class VariableRef:
    """One variable as the model description declares it."""

    name: str
    value_reference: int
    type: str                   #: Float64, Int32, Boolean, ...
    causality: str
    variability: str
    shape: tuple[int, ...]      #: () for a scalar, (n,) or (n, m) for arrays (FMI 3.0 <Dimension>s)
    unit: str | None
    start: str | None
    description: str | None = None
    min: float | None = None
    max: float | None = None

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
        return fmpy.read_model_description(str(fmu_path), validate=validate)
    except Exception as error:  # noqa: BLE001 - fmpy raises bare Exceptions, lxml and zipfile errors
        failure = error
    version = fmi_version(fmu_path)   # an FMU of another FMI version: say that, not what the schema says
    if version is not None and version != SUPPORTED_FMI_VERSION:
        raise ImporterError(f"{fmu_path}: an FMI {version} FMU; this importer runs FMI {SUPPORTED_FMI_VERSION} "
                            "Co-Simulation FMUs only")
    reason = "its model description does not validate" if version else "not a readable FMU"
    raise ImporterError(f"{fmu_path}: {reason}: {' '.join(str(failure).split())}")


def fmi_version(fmu_path: Path | str) -> str | None:
    """The fmiVersion attribute of an FMU's modelDescription.xml, or None if it cannot be read."""
    try:
        path = Path(fmu_path)
        if path.is_dir():
            stream = (path / "modelDescription.xml").open("rb")
        else:
            stream = zipfile.ZipFile(path).open("modelDescription.xml")
        with stream:
            _, root = next(ElementTree.iterparse(stream, events=("start",)))
        return root.get("fmiVersion")
    except (OSError, KeyError, zipfile.BadZipFile, ElementTree.ParseError, StopIteration):
        return None


def variable_refs(description: ModelDescription) -> dict[str, VariableRef]:
    """name -> VariableRef for every variable of a model description."""
    refs = {}
    for v in description.modelVariables:
        shape = tuple(int(d.start) for d in v.dimensions or [])
        refs[v.name] = VariableRef(v.name, v.valueReference, v.type, v.causality, v.variability, shape,
                                   v.unit if v.type == "Float64" else None, v.start, v.description,
                                   float(v.min) if v.min is not None else None,
                                   float(v.max) if v.max is not None else None)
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
        self._buffers: dict[str, _Buffer] = {}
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

    def initialize(self, start_time_s: float = 0.0, parameters: dict[str, object] | None = None) -> None:
        """Enter initialization, set `parameters` (name -> value), exit initialization."""
        self._call("fmi3EnterInitializationMode",
                   lambda: self._slave.enterInitializationMode(startTime=start_time_s))
        self.time_s = start_time_s
        for name, value in (parameters or {}).items():
            try:
                self.set(name, value)
            except FmuCallError as error:
                error.variable = name
                raise
        self._call("fmi3ExitInitializationMode", self._slave.exitInitializationMode)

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

    def _buffer(self, name: str) -> _Buffer:
        """ctypes value-reference and value arrays for one variable and its prepared get and set, made once."""
        if name not in self._buffers:
            ref = self.ref(name)
            if ref.type not in VALUE_TYPES:
                raise ImporterError(f"{self.name}.{name}: variables of type {ref.type} are not supported")
            vrs = (fmi3ValueReference * 1)(ref.value_reference)
            values = (VALUE_TYPES[ref.type] * ref.count)()
            self._buffers[name] = _Buffer(vrs, values, ref.type, self._raw.values_call("Get", ref.type, vrs, values),
                                          self._raw.values_call("Set", ref.type, vrs, values))
        return self._buffers[name]

    def get(self, name: str) -> np.ndarray | float | int | bool:
        """Value of one variable: a scalar, or a flat numpy array for an array variable."""
        ref = self.ref(name)
        array = np.ctypeslib.as_array(self.get_buffer(name)).copy()
        if ref.type == "Boolean":
            array = array.astype(bool)
        return array if ref.is_array else array[0].item()

    def set(self, name: str, value: object) -> None:
        """Set one variable from a scalar or an array-like of its size."""
        ref = self.ref(name)
        flat = np.atleast_1d(np.asarray(value)).ravel()
        if flat.size != ref.count:
            raise HexapodError(f"{self.name}.{name} holds {ref.count} values, got {flat.size}")
        buffer = self._buffer(name)
        if buffer.type_name == "Float64":
            np.ctypeslib.as_array(buffer.values)[:] = flat
        else:
            for i, item in enumerate(flat):
                buffer.values[i] = bool(item) if buffer.type_name == "Boolean" else int(item)
        self.call(buffer.set)

    def get_buffer(self, name: str) -> ctypes.Array:
        """Read one variable into its ctypes buffer and return that buffer (no copy; reused next call)."""
        buffer = self._buffer(name)
        self.call(buffer.get)
        return buffer.values

    def getter(self, name: str) -> tuple[PreparedCall, ctypes.Array]:
        """A prepared get of variable `name` into its reused ctypes buffer, and that buffer (`call` it)."""
        buffer = self._buffer(name)
        return buffer.get, buffer.values

    def set_buffer(self, name: str, values: ctypes.Array) -> None:
        """Set one variable from a ctypes buffer of its type and size (e.g. another FMU's get_buffer)."""
        self.call(self.setter(name, values))

    def setter(self, name: str, values: ctypes.Array) -> PreparedCall:
        """A prepared set of variable `name` from `values`, a ctypes array of its type and size read at each call
        (another FMU's get_buffer, for a connection): `call(setter)` sets it without converting anything."""
        buffer = self._buffer(name)
        if values is buffer.values:
            return buffer.set
        if len(values) != len(buffer.values) or values._type_ is not buffer.values._type_:
            raise HexapodError(f"{self.name}.{name} holds {len(buffer.values)} {buffer.type_name} values, got a "
                               f"buffer of {len(values)} {values._type_.__name__}")
        return self._raw.values_call("Set", buffer.type_name, buffer.vrs, values)

    def reader(self, names: list[str]) -> VariableReader:
        """A reader of all `names` with one get call per variable type (fast, for logging and recording)."""
        return VariableReader(self, names)

    def batch_getter(self, type_name: str, vrs: ctypes.Array, values: ctypes.Array) -> PreparedCall:
        """One prepared fmi3Get<type> of several variables into a caller-owned buffer (VariableReader's)."""
        return self._raw.values_call("Get", type_name, vrs, values)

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


@dataclass(frozen=True)
class _Buffer:
    """One variable's ctypes arrays and its prepared get (into `values`) and set (from `values`)."""

    vrs: ctypes.Array
    values: ctypes.Array
    type_name: str
    get: PreparedCall
    set: PreparedCall


class VariableReader:
    """Reads a fixed set of variables of one FMU with one get call per type into reused buffers.

    After `read()`, `views[name]` is a flat numpy view of that variable's values and `blocks` the
    per-type flat buffers (views point into them; both are overwritten by the next read)."""

    def __init__(self, instance: FmuInstance, names: list[str]) -> None:
        self.instance = instance
        self.names = list(names)
        groups: dict[str, list[str]] = {}
        for name in self.names:
            groups.setdefault(instance.ref(name).type, []).append(name)
        self._calls: list[PreparedCall] = []
        self.blocks: list[np.ndarray] = []
        self.views: dict[str, np.ndarray] = {}
        #: name -> (block index, start, stop)
        self.layout: dict[str, tuple[int, int, int]] = {}
        for block, (type_name, members) in enumerate(groups.items()):
            if type_name not in VALUE_TYPES:
                raise ImporterError(f"{instance.name}: variables of type {type_name} are not supported "
                                    f"({', '.join(members)})")
            refs = [instance.ref(n) for n in members]
            vrs = (fmi3ValueReference * len(refs))(*[r.value_reference for r in refs])
            total = sum(r.count for r in refs)
            values = (VALUE_TYPES[type_name] * total)()
            view = np.ctypeslib.as_array(values)
            self._calls.append(instance.batch_getter(type_name, vrs, values))
            self.blocks.append(view)
            start = 0
            for name, ref in zip(members, refs, strict=True):
                self.layout[name] = (block, start, start + ref.count)
                self.views[name] = view[start:start + ref.count]
                start += ref.count

    def read(self) -> None:
        call = self.instance.call
        for prepared in self._calls:
            call(prepared)
