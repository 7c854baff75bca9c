"""Log channels: the signal groups of each FMU instance, their JSON Schemas, and the sampler that reads them.

A channel belongs to one FMU instance and is published on /<instance>/<group>. Which groups an
instance has comes from its registry entry (`components/registry.py`); an FMU without one gets
every output on /<instance>/outputs. Every field is an FMU variable, and its schema (type, array
lengths, unit, description) comes from the model description, so the schema says what is written.
"""

from __future__ import annotations

import base64
from dataclasses import dataclass

import numpy as np

from components.fmi3.importer import FmuInstance, VariableRef
from components.fmi3.types import TYPES

#: The master's own topic, switched by the channel name "events".
EVENTS_CHANNEL = "events"
EVENTS_TOPIC = "/events"

@dataclass(frozen=True)
class Field:
    """One field of a channel: the FMU variable behind it."""

    name: str
    variable: VariableRef

    @property
    def shape(self) -> tuple[int, ...]:
        return self.variable.shape


@dataclass(frozen=True)
class Channel:
    component: str             #: the FMU instance
    group: str
    fields: tuple[Field, ...]

    @property
    def topic(self) -> str:
        return f"/{self.component}/{self.group}"

    @property
    def schema_name(self) -> str:
        return f"hexapod.{self.group}"


def field_schema(field: Field) -> dict:
    """JSON Schema of one field: its JSON type (an integer type's limits, an Enumeration's items by name, a Binary's
    base64 encoding), nested arrays of its shape, unit, description and FMI type (`fmiType`, an annotation:
    readers keep Int64 and UInt64 exact by it)."""
    ref = field.variable
    fmi = TYPES[ref.type]
    schema: dict = {"type": fmi.json_type}
    if ref.type == "Enumeration" and ref.items:
        schema["oneOf"] = [{"const": value, "title": name} for name, value in ref.items.items()]
    elif fmi.kind == "integer":
        schema["minimum"], schema["maximum"] = fmi.limits
    if fmi.kind == "binary":
        schema["contentEncoding"] = "base64"
        schema["contentMediaType"] = "application/octet-stream"
    for size in reversed(field.shape):
        schema = {"type": "array", "items": schema, "minItems": size, "maxItems": size}
    schema["description"] = (ref.description or ref.name) + (f" ({ref.unit})" if ref.unit else "")
    schema["fmiType"] = ref.type      # annotation keywords: validators ignore them, readers can use them
    if ref.unit:
        schema["unit"] = ref.unit
    return schema


def json_schema(channel: Channel) -> dict:
    return {"type": "object", "title": channel.schema_name,
            "properties": {f.name: field_schema(f) for f in channel.fields},
            "required": [f.name for f in channel.fields], "additionalProperties": False}


EVENT_SCHEMA = {"type": "object", "title": "hexapod.event",
                "properties": {"kind": {"type": "string", "description": "rollback, interrupted, error, ..."},
                               "component": {"type": "string", "description": "the FMU instance, or master"},
                               "detail": {"type": "string"}},
                "required": ["kind", "component", "detail"], "additionalProperties": False}


def make_channels(instance: str, groups: dict[str, tuple[tuple[str, str], ...]],
                  variables: dict[str, VariableRef]) -> list[Channel]:
    """The channels of one instance from its groups (group -> (field, variable))."""
    return [Channel(instance, group, tuple(Field(name, variables[variable]) for name, variable in fields))
            for group, fields in groups.items()]


class Sampler:
    """Reads every channel's fields from the FMU instances: one batched get per FMU and type."""

    def __init__(self, instances: dict[str, FmuInstance], channels: list[Channel],
                 extra_variables: dict[str, tuple[str, ...]] | None = None) -> None:
        """`extra_variables`: instance -> more variables to read (e.g. for a derived log topic)."""
        self.channels = channels
        by_component: dict[str, list[str]] = {}
        for channel in channels:
            names = by_component.setdefault(channel.component, [])
            names += [f.variable.name for f in channel.fields if f.variable.name not in names]
        for component, variables in (extra_variables or {}).items():
            names = by_component.setdefault(component, [])
            names += [v for v in variables if v not in names]
        self.readers = {component: instances[component].reader(names) for component, names in by_component.items()}

    def read(self) -> None:
        """Read the current values (into the readers' buffers)."""
        for reader in self.readers.values():
            reader.read()

    def message(self, channel: Channel) -> dict[str, object]:
        """One channel's message from the last read: field -> a number or bool, or a numpy view of the
        field's shape (the views change with the next read: encode before reading again)."""
        views = self.readers[channel.component].views
        message = {}
        for f in channel.fields:
            value = views[f.variable.name]
            if value.dtype == object:          # String (str) and Binary (bytes, written as base64 text)
                items = [base64.b64encode(v).decode() if isinstance(v, bytes) else v for v in value]
                message[f.name] = np.array(items, dtype=object).reshape(f.shape).tolist() if f.shape else items[0]
            else:
                message[f.name] = value.reshape(f.shape) if f.shape else value[0].item()
        return message

    def views(self, component: str) -> dict[str, np.ndarray]:
        """variable -> flat view of the last read, for one instance."""
        return self.readers[component].views
