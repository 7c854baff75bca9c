"""Values of every FMI 3.0 type between Python and an FMU: checked conversions and the ctypes buffers of one get/set.

Python holds Float32/Float64 as float, the integer types and Enumeration as int (exact: Int64 and UInt64 never
pass through a float), Boolean as bool, String as str (UTF-8 on the wire) and Binary as bytes. An array variable
is a flat numpy array: of the type's dtype for numbers and Booleans, of objects for String and Binary.
"""

from __future__ import annotations

import ctypes
import math
import re
from collections.abc import Sequence
from ctypes import c_char_p, c_size_t, c_void_p

import numpy as np
from fmpy.fmi3 import fmi3ValueReference

from components.fmi3.raw import PreparedCall, RawFunctions
from components.fmi3.types import TYPES, FmiType

FLOAT32_MAX = float(np.finfo(np.float32).max)
#: A Binary written as text: hexadecimal digits, two per byte
HEX_BYTES = re.compile(r"(0x)?(?:[0-9a-fA-F]{2})*")


def convert(fmi: FmiType, value: object, label: str, items: dict[str, int] | None = None) -> object:
    """`value` as the Python value of one `fmi` element; ValueError naming `label` if the type cannot hold it (an
    integer out of the type's range or not whole, a Float32 overflow, a bool for a number, ...). An Enumeration
    takes an item's name from `items` (name -> value). Whether it lies within the variable's min and max is the
    FMU's to check (FMI 3.0), and the scenario's before the run (`check_range`)."""
    kind = fmi.kind
    if kind == "boolean":
        if not isinstance(value, bool | np.bool_):
            raise ValueError(f"{label} is Boolean, got {value!r}")
        return bool(value)
    if kind == "string":
        if not isinstance(value, str):
            raise ValueError(f"{label} is a String, got {value!r}")
        if "\0" in value:
            raise ValueError(f"{label}: a String cannot hold a NUL character")
        return value
    if kind == "binary":
        if isinstance(value, str):            # FMI's own text form of a Binary (its start attribute)
            if not HEX_BYTES.fullmatch(value):
                raise ValueError(f"{label} is Binary: a string of hexadecimal digits, two per byte (an optional "
                                 f"0x first), got {value!r}")
            return bytes.fromhex(value.removeprefix("0x"))
        if not isinstance(value, bytes | bytearray):
            raise ValueError(f"{label} is Binary, got {type(value).__name__} (bytes, or a string of hexadecimal "
                             "digits)")
        return bytes(value)
    if isinstance(value, bool | np.bool_):
        raise ValueError(f"{label} is {fmi.name}, got {value!r}")
    if fmi.name == "Enumeration" and isinstance(value, str) and items:
        if value not in items:
            raise ValueError(f"{label}: no item '{value}'; the items are {', '.join(items)}")
        value = items[value]
    if kind == "integer":
        number = _exact_integer(value, label, fmi)
        low, high = fmi.limits
        if not low <= number <= high:
            raise ValueError(f"{label} = {number} does not fit {fmi.name} ({low} to {high})")
        return number
    if not isinstance(value, int | float | np.integer | np.floating):
        raise ValueError(f"{label} is {fmi.name}, got {value!r}")
    number = float(value)
    if fmi.name == "Float32" and math.isfinite(number) and abs(number) > FLOAT32_MAX:
        raise ValueError(f"{label} = {value} does not fit Float32")
    return number


def check_range(value: object, label: str, bounds: tuple[object, object],
                items: dict[str, int] | None = None) -> None:
    """ValueError unless a converted value is finite, within `bounds` (min, max; None for none) and, for an
    Enumeration with `items`, one of its items' values."""
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"{label} must be finite, got {value}")
    if items and isinstance(value, int) and value not in items.values():
        raise ValueError(f"{label} = {value} is not an item of its enumeration "
                         f"({', '.join(f'{k} = {v}' for k, v in items.items())})")
    low, high = bounds
    if isinstance(value, int | float):
        if low is not None and value < low:
            raise ValueError(f"{label} = {value} is below its minimum {low}")
        if high is not None and value > high:
            raise ValueError(f"{label} = {value} is above its maximum {high}")


def _exact_integer(value: object, label: str, fmi: FmiType) -> int:
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating) and math.isfinite(value) and float(value).is_integer():
        if abs(value) > 2**53:
            raise ValueError(f"{label} = {value!r}: a float this large is not an exact integer; write it as one")
        return int(value)
    raise ValueError(f"{label} is {'an integer' if fmi.name != 'Enumeration' else 'an Enumeration'}, got {value!r}")


class ValueBlock:
    """The buffers of one get/set call of variables of one type (`count` values in all): `get` then `values()`
    reads them, `put(...)` then `set` writes them. For numbers and Booleans the values live in a C array that
    `view` shows (no copy); String and Binary values are decoded from the FMU's pointers after each get."""

    def __init__(self, raw: RawFunctions, type_name: str, value_references: Sequence[int], count: int) -> None:
        self.type = TYPES[type_name]
        self.count = count
        self.vrs = (fmi3ValueReference * len(value_references))(*value_references)
        kind = self.type.kind
        self._keep: list[object] = []          # what a set's pointers point to, alive until the next put
        if kind == "string":
            self.buffer = (c_char_p * count)()
            self.get = raw.string_call("Get", self.vrs, self.buffer)
            self.set = raw.string_call("Set", self.vrs, self.buffer)
            self.view = np.empty(count, dtype=object)
        elif kind == "binary":
            self.sizes, self.buffer = (c_size_t * count)(), (c_void_p * count)()
            self.get = raw.binary_call("Get", self.vrs, self.sizes, self.buffer)
            self.set = raw.binary_call("Set", self.vrs, self.sizes, self.buffer)
            self.view = np.empty(count, dtype=object)
        else:
            self.buffer = (self.type.ctype * count)()
            self.get: PreparedCall = raw.values_call("Get", type_name, self.vrs, self.buffer)
            self.set: PreparedCall = raw.values_call("Set", type_name, self.vrs, self.buffer)
            self.view = np.ctypeslib.as_array(self.buffer)     # bool for fmi3Boolean (c_bool)

    @property
    def decodes(self) -> bool:
        """Whether `values()` has work to do after a get (String and Binary)."""
        return self.type.kind in ("string", "binary")

    def values(self) -> np.ndarray:
        """The values of the last get: the live view (numbers), or freshly decoded objects (String, Binary)."""
        kind = self.type.kind
        if kind == "string":
            for i, raw in enumerate(self.buffer):
                self.view[i] = raw.decode("utf-8", "replace") if raw is not None else ""
        elif kind == "binary":
            for i, (pointer, size) in enumerate(zip(self.buffer, self.sizes, strict=True)):
                self.view[i] = ctypes.string_at(pointer, size) if pointer else b""
        return self.view

    def put(self, flat: Sequence[object]) -> None:
        """Fill the buffers for a set from `flat`, values already converted (`convert`) for this type."""
        kind = self.type.kind
        if kind == "string":
            self._keep = [v.encode("utf-8") for v in flat]
            for i, encoded in enumerate(self._keep):
                self.buffer[i] = encoded
        elif kind == "binary":
            self._keep = [ctypes.create_string_buffer(bytes(v), max(len(v), 1)) for v in flat]
            for i, (value, kept) in enumerate(zip(flat, self._keep, strict=True)):
                self.buffer[i] = ctypes.cast(kept, c_void_p)
                self.sizes[i] = len(value)
        elif self.type.kind == "float":
            self.view[:] = np.asarray(flat, dtype=np.float64)
        else:
            for i, value in enumerate(flat):
                self.buffer[i] = value
