"""FMI 3.0's variable types in one table: their C value types, numpy dtypes, JSON types and integer limits.

Every numeric type and Boolean is got and set with its own fmi3Get<T>/fmi3Set<T>; Enumeration through the Int64
functions (FMI 3.0, section 2.2.6.4); String and Binary through functions of their own (pointers owned by the
FMU on get, copied by it on set). Clock variables belong to event mode, which this importer does not enter.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from fmpy.fmi3 import (
    fmi3Boolean,
    fmi3Float32,
    fmi3Float64,
    fmi3Int8,
    fmi3Int16,
    fmi3Int32,
    fmi3Int64,
    fmi3UInt8,
    fmi3UInt16,
    fmi3UInt32,
    fmi3UInt64,
)

TypeKind = Literal["float", "integer", "boolean", "string", "binary"]


@dataclass(frozen=True)
class FmiType:
    """One FMI 3.0 value type."""

    name: str
    kind: TypeKind
    function: str                  #: the fmi3Get<function> / fmi3Set<function> that carries it
    ctype: type | None             #: the C value type of a numeric or Boolean getter's array; None for String, Binary
    dtype: np.dtype                #: how its values are held in Python (object: str or bytes)
    limits: tuple[int, int] | None = None     #: an integer type's smallest and largest value

    @property
    def json_type(self) -> str:
        return {"float": "number", "integer": "integer", "boolean": "boolean"}.get(self.kind, "string")


def _integer(name: str, ctype: type, dtype: type) -> FmiType:
    info = np.iinfo(dtype)
    return FmiType(name, "integer", name, ctype, np.dtype(dtype), (int(info.min), int(info.max)))


TYPES: dict[str, FmiType] = {t.name: t for t in (
    FmiType("Float32", "float", "Float32", fmi3Float32, np.dtype(np.float32)),
    FmiType("Float64", "float", "Float64", fmi3Float64, np.dtype(np.float64)),
    _integer("Int8", fmi3Int8, np.int8),
    _integer("UInt8", fmi3UInt8, np.uint8),
    _integer("Int16", fmi3Int16, np.int16),
    _integer("UInt16", fmi3UInt16, np.uint16),
    _integer("Int32", fmi3Int32, np.int32),
    _integer("UInt32", fmi3UInt32, np.uint32),
    _integer("Int64", fmi3Int64, np.int64),
    _integer("UInt64", fmi3UInt64, np.uint64),
    FmiType("Boolean", "boolean", "Boolean", fmi3Boolean, np.dtype(bool)),
    FmiType("Enumeration", "integer", "Int64", fmi3Int64, np.dtype(np.int64),
            (int(np.iinfo(np.int64).min), int(np.iinfo(np.int64).max))),
    FmiType("String", "string", "String", None, np.dtype(object)),
    FmiType("Binary", "binary", "Binary", None, np.dtype(object)),
)}

#: The FMI 3.0 types this importer cannot exchange, with the reason given to a user.
UNSUPPORTED_TYPES = {"Clock": "Clock variables tick in event mode, which this importer does not enter"}
