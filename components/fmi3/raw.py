"""The hot FMI calls (doStep, get/set of values, FMU state) as raw ctypes calls: one small adapter.

fmpy's `FMU3Slave` wraps every FMI function in Python that checks the status and may log the
call; that costs a few microseconds per call, as much as the CPG's whole step. The co-simulation
makes tens of such calls per communication step, so it calls the shared library directly.

What this adapter takes from fmpy is public: the library path that fmpy loads (the FMI 3.0 layout
`binaries/<platform>/<modelIdentifier>.so` of the unpacked FMU) and `FMU3Slave.component`, the
instance pointer returned by fmi3InstantiateCoSimulation. It opens the library itself (dlopen gives
the same handle, so these are the very functions fmpy instantiated with) and declares its own
calls from the FMI 3.0 headers' types (`PreparedCall`), so it does not depend on how fmpy stores its
function pointers. `RawFunctions.load` checks at load time that every function exists and that the instance
pointer is there, and raises ImporterError naming what is missing.
"""

from __future__ import annotations

import ctypes
from ctypes import c_double, c_int, c_size_t, c_void_p
from pathlib import Path

from fmpy.fmi3 import fmi3Boolean, fmi3ValueReference

from components.errors import ImporterError
from components.fmi3.types import TYPES

#: The functions checked when the library is loaded (every FMU steps and every one we run saves state); the
#: getters and setters of each type are looked up when a variable of that type is first used.
FUNCTIONS = ("fmi3DoStep", "fmi3GetFMUState", "fmi3SetFMUState")


def library_path(unzip_directory: Path | str, model_identifier: str, platform: str) -> Path:
    """The FMU's shared library for `platform` (FMI 3.0 layout)."""
    return Path(unzip_directory) / "binaries" / platform / f"{model_identifier}.so"


#: What a function without argtypes may be given: ctypes scalars, arrays and byref()s.
_CTYPES_ARGUMENTS = (ctypes._SimpleCData, ctypes.Array, type(ctypes.byref(c_int())))


class PreparedCall:
    """One FMI call with every argument a ctypes object made once: calling it converts nothing.

    ctypes' conversion of declared argument types costs more than a short FMI call itself (a few microseconds
    per call here, tens of calls per communication step), so the hot calls are prepared: the functions carry no
    `argtypes`, and only this module builds their arguments, each of its C type (fmi3Functions.h):
    `c_void_p` instance, value-reference and value arrays, `c_size_t` counts, `c_double` times."""

    __slots__ = ("arguments", "function", "name")

    def __init__(self, name: str, function: ctypes._CFuncPtr, arguments: tuple) -> None:
        for argument in arguments:     # a bare Python int would go through as a 32-bit C int: refuse it here
            if not isinstance(argument, _CTYPES_ARGUMENTS):
                raise TypeError(f"{name}: argument {argument!r} is not a ctypes object")
        self.name, self.function, self.arguments = name, function, arguments

    def __call__(self) -> int:
        return self.function(*self.arguments)


class RawFunctions:
    """Direct calls into one FMU instance. Every call returns the FMI status (0 OK ... 4 Fatal)."""

    def __init__(self, instance: c_void_p, functions: dict[str, ctypes._CFuncPtr],
                 library: ctypes.CDLL | None = None) -> None:
        #: shared by every prepared call of this instance and read at each call: `release` sets it to NULL
        self.instance = instance
        self._functions = functions
        self._library = library
        self._time_s, self._step_s = c_double(), c_double()
        self._no_set_state_prior = {True: fmi3Boolean(True), False: fmi3Boolean(False)}

    @classmethod
    def load(cls, library: Path, instance: object) -> RawFunctions:
        """The functions of `library` bound to `instance` (fmpy's FMU3Slave.component)."""
        if not library.is_file():
            raise ImporterError(f"raw FMI calls: no shared library at {library}")
        if not isinstance(instance, int | c_void_p) or not instance:
            raise ImporterError(f"raw FMI calls: fmpy's FMU3Slave.component is {instance!r}, not an instance "
                                f"pointer (has fmpy {_fmpy_version()} changed how it keeps it?)")
        dll = ctypes.CDLL(str(library))
        functions = {}
        for name in FUNCTIONS:
            try:
                function = dll[name]        # a new function object: no argtypes, whatever else loaded the library
            except AttributeError:
                raise ImporterError(f"raw FMI calls: {library.name} does not export {name}") from None
            function.restype = c_int
            functions[name] = function
        return cls(c_void_p(instance) if isinstance(instance, int) else instance, functions, dll)

    def function(self, name: str) -> ctypes._CFuncPtr:
        """The library's function `name` (FMI 3.0 requires every function; ImporterError names a missing one)."""
        if name not in self._functions:
            if self._library is None:
                raise ImporterError(f"raw FMI calls: {name} was not loaded")
            try:
                function = self._library[name]
            except AttributeError:
                raise ImporterError(f"raw FMI calls: the FMU's library does not export {name}") from None
            function.restype = c_int
            self._functions[name] = function
        return self._functions[name]

    def values_call(self, direction: str, type_name: str, vrs: ctypes.Array, values: ctypes.Array) -> PreparedCall:
        """fmi3Get<T> or fmi3Set<T> (`direction` "Get" or "Set") of `vrs` into or from `values`, whose length is
        the number of values, for a numeric, Boolean or Enumeration type (Enumeration goes through Int64)."""
        fmi = TYPES[type_name]
        if vrs._type_ is not fmi3ValueReference or values._type_ is not fmi.ctype:
            raise TypeError(f"fmi3{direction}{fmi.function}: arrays of {vrs._type_.__name__} and "
                            f"{values._type_.__name__}, not of fmi3ValueReference and {type_name}")
        name = f"fmi3{direction}{fmi.function}"
        return PreparedCall(name, self.function(name), (self.instance, vrs, c_size_t(len(vrs)), values,
                                                        c_size_t(len(values))))

    def string_call(self, direction: str, vrs: ctypes.Array, values: ctypes.Array) -> PreparedCall:
        """fmi3GetString / fmi3SetString of `vrs` into or from `values`, an array of c_char_p (on get the pointers
        are the FMU's, valid until its next call)."""
        if vrs._type_ is not fmi3ValueReference or values._type_ is not ctypes.c_char_p:
            raise TypeError(f"fmi3{direction}String: arrays of fmi3ValueReference and c_char_p expected")
        name = f"fmi3{direction}String"
        return PreparedCall(name, self.function(name), (self.instance, vrs, c_size_t(len(vrs)), values,
                                                        c_size_t(len(values))))

    def binary_call(self, direction: str, vrs: ctypes.Array, sizes: ctypes.Array, values: ctypes.Array) -> PreparedCall:
        """fmi3GetBinary / fmi3SetBinary of `vrs` with `sizes` (c_size_t) and `values` (c_void_p: each value's
        bytes; on get the FMU's, valid until its next call)."""
        if (vrs._type_ is not fmi3ValueReference or sizes._type_ is not c_size_t or values._type_ is not c_void_p
                or len(sizes) != len(values)):
            raise TypeError(f"fmi3{direction}Binary: arrays of fmi3ValueReference, c_size_t and c_void_p expected")
        name = f"fmi3{direction}Binary"
        return PreparedCall(name, self.function(name), (self.instance, vrs, c_size_t(len(vrs)), sizes, values,
                                                        c_size_t(len(values))))

    def do_step(self, time_s: float, step_s: float, no_set_state_prior: bool, out: tuple) -> int:
        """fmi3DoStep; `out` holds byref()s of (eventHandlingNeeded, terminate, earlyReturn, lastSuccessfulTime)."""
        self._time_s.value, self._step_s.value = time_s, step_s      # one instance, one thread (FMI's rule)
        return self._functions["fmi3DoStep"](self.instance, self._time_s, self._step_s,
                                            self._no_set_state_prior[bool(no_set_state_prior)], *out)

    def get_state_call(self, state: c_void_p) -> PreparedCall:
        """fmi3GetFMUState into `state` (memory reused when `state` is already set)."""
        return PreparedCall("fmi3GetFMUState", self._functions["fmi3GetFMUState"],
                            (self.instance, ctypes.byref(state)))

    def set_state_call(self, state: c_void_p) -> PreparedCall:
        return PreparedCall("fmi3SetFMUState", self._functions["fmi3SetFMUState"], (self.instance, state))

    def release(self) -> None:
        """After the instance is freed: every prepared call passes NULL, which the FMU refuses (fmi3Error),
        instead of a dangling pointer."""
        self.instance.value = None


def _fmpy_version() -> str:
    import fmpy

    return getattr(fmpy, "__version__", "?")
