"""Read a run's MCAP log back, tolerating a cut-off or damaged file.

A log whose writer died keeps every complete chunk; a damaged chunk (its CRC) is skipped and the
rest read (`cosim.mcap_scan`). `LogData.truncated` says the end (footer, summary) is missing or
damaged; `LogData.damage` says what was skipped and where. Only the channel groups (schema
`hexapod.<group>` on /<instance>/<group>) and /events are decoded; components' extra topics (/tf,
/robot_description) are left for viewers.
"""

from __future__ import annotations

import base64
import binascii
import json
import unicodedata
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import orjson
from mcap.records import Attachment, Channel, Message, Metadata, Schema

from components.errors import LogError
from components.fmi3.types import TYPES, FmiType
from components.hooks import InstanceSignals, Series
from cosim.channels import EVENTS_TOPIC
from cosim.mcap_scan import McapScan
from cosim.scenario import NOT_IN_NAMES


@dataclass
class LogData:
    path: Path
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    series: dict[str, Series] = field(default_factory=dict)   #: /<instance>/<group> -> Series
    events: list[dict] = field(default_factory=list)
    attachments: dict[str, bytes] = field(default_factory=dict)
    truncated: bool = False     #: the footer or summary is missing or damaged
    damage: list[str] = field(default_factory=list)   #: what was skipped, and where

    def warnings(self) -> list[str]:
        """One line per problem, for a user: the cut-off end and each damaged part."""
        end = [f"{self.path} is cut off or its end is damaged (no sound footer); read up to its last sound "
               "chunk"] if self.truncated else []
        return end + [f"{self.path}: {what}" for what in self.damage]

    @property
    def scenario_name(self) -> str:
        """The run's name, its unprintable characters (a foreign writer's escapes, bidirectional overrides) as '?'."""
        name = self.metadata.get("scenario", {}).get("name", self.path.stem)
        return "".join("?" if unicodedata.category(c) in NOT_IN_NAMES else c for c in name)

    def instances(self) -> dict[str, str | None]:
        """instance -> its registry entry (None for an FMU the registry did not know), from the metadata;
        for a log without that record, every topic prefix with the prefix as its entry name."""
        if "components" in self.metadata:
            kinds = {name: _json_object(text).get("kind") for name, text in self.metadata["components"].items()}
            return {name: kind if isinstance(kind, str) else None for name, kind in kinds.items()}
        return {topic.split("/")[1]: topic.split("/")[1] for topic in self.series}

    def signals(self, instance: str) -> InstanceSignals:
        """The channel groups of one instance."""
        prefix = f"/{instance}/"
        described = _json_object(self.metadata.get("components", {}).get(instance, "{}"))
        return InstanceSignals(instance, self.scenario_name,
                               {t[len(prefix):]: s for t, s in self.series.items() if t.startswith(prefix)},
                               start if isinstance(start := described.get("start_values"), dict) else {})


#: Rows a SeriesBuilder column starts with; it doubles when full (at most half of it unused).
FIRST_ROWS = 256


def _array(value: object) -> np.ndarray:
    """`value` as an array; a ragged list (a foreign writer's) as an object array, which no column takes."""
    try:
        return np.asarray(value)
    except ValueError:
        return np.empty(0, dtype=object)


class _Column:
    """One field's values, row by row into an array that doubles when full: booleans, integers (int64, widened to
    float64 if a float comes) or floats, each of one shape; anything else makes the column unusable (`bad`)."""

    def __init__(self, first: np.ndarray) -> None:
        self.shape, self.kind = first.shape, first.dtype.kind
        self.bad = first.dtype.kind not in "biuf"
        self.array = np.empty((FIRST_ROWS, *self.shape), self.dtype()) if not self.bad else np.empty(0)

    def dtype(self) -> type:
        return bool if self.kind == "b" else np.int64 if self.kind in "iu" else np.float64

    def put(self, row: int, value: object) -> None:
        array = _array(value)
        kind = array.dtype.kind
        if array.shape != self.shape or kind not in "biuf" or (kind == "b") != (self.kind == "b"):
            self.bad = True
            return
        if kind == "f" and self.kind in "iu":            # an integer field that turns out to hold floats
            self.kind = "f"
            self.array = self.array.astype(np.float64)
        self._store(row, array)

    def _store(self, row: int, array: np.ndarray) -> None:
        if row == len(self.array):
            grown = np.empty((2 * row, *self.shape), self.array.dtype)
            grown[:row] = self.array
            self.array = grown
        self.array[row] = array if self.shape or array.dtype != object else array[()]   # a str, not a 0-d array

    def values(self, rows: int) -> np.ndarray:
        return self.array[:rows].copy() if rows < len(self.array) else self.array


class _TypedColumn(_Column):
    """A field whose schema names its FMI type (`fmiType`, our writer's): held in that type's dtype, so Int64 and
    UInt64 stay exact; String values as str objects, Binary ones decoded from base64 to bytes."""

    def __init__(self, first: object, fmi: FmiType) -> None:
        self.fmi = fmi
        self.bad = False
        first_array = self._convert(first)
        self.shape = first_array.shape if first_array is not None else ()
        self.bad = first_array is None
        self.array = np.empty((FIRST_ROWS, *self.shape), fmi.dtype)

    def _convert(self, value: object) -> np.ndarray | None:
        """`value` as an array of the field's dtype, or None if it is not of the field's type."""
        kind = self.fmi.kind
        try:
            if kind in ("string", "binary"):
                array = np.array(value, dtype=object)
                if not all(isinstance(v, str) for v in array.flat):
                    return None
                if kind == "binary":
                    decoded = [base64.b64decode(v, validate=True) for v in array.flat]
                    array = np.array(decoded + [None], dtype=object)[:-1].reshape(array.shape)  # bytes stay whole
                return array
            array = np.array(value)
            if kind == "boolean":
                return array if array.dtype.kind == "b" else None
            if kind == "integer":                        # exact: a value outside the type is refused, not wrapped
                return np.array(value, dtype=self.fmi.dtype) if array.dtype.kind in "iu" else None
            return array.astype(self.fmi.dtype, copy=False) if array.dtype.kind in "iuf" else None
        except (ValueError, TypeError, OverflowError, binascii.Error):
            return None

    def put(self, row: int, value: object) -> None:
        array = self._convert(value)
        if array is None or array.shape != self.shape:
            self.bad = True
            return
        self._store(row, array)


class SeriesBuilder:
    """One channel's messages stacked as they are read (about 8 bytes a value, against about 1 kB a decoded message
    kept whole): the fields of the first message are the series' fields; a message missing one (a cut-off write) is
    left out; a field that is not numbers of one shape in every message (a foreign writer's) is left out, named in
    `left_out`."""

    def __init__(self, field_types: dict[str, str] | None = None) -> None:
        """`field_types`: field -> its FMI type, where the channel's schema says (typed columns for those)."""
        self.names: list[str] | None = None
        self.columns: dict[str, _Column] = {}
        self.times: list[float] = []
        self.field_types = field_types or {}

    def add(self, time_s: float, message: dict) -> None:
        if self.names is None:
            self.names = list(message)
            self.columns = {name: _TypedColumn(message[name], TYPES[self.field_types[name]])
                            if self.field_types.get(name) in TYPES else _Column(_array(message[name]))
                            for name in self.names}
        if any(name not in message for name in self.names):
            return
        row = len(self.times)
        for name, column in self.columns.items():
            if not column.bad:
                column.put(row, message[name])
        self.times.append(time_s)

    @property
    def left_out(self) -> list[str]:
        return [name for name, column in self.columns.items() if column.bad]

    def series(self) -> Series:
        rows = len(self.times)
        return Series(np.array(self.times), {name: column.values(rows) for name, column in self.columns.items()
                                             if not column.bad})


def series_from_messages(rows: list[tuple[float, dict]]) -> tuple[Series, list[str]]:
    """(Series, the fields left out) of (time, message) rows (SeriesBuilder)."""
    builder = SeriesBuilder()
    for time_s, message in rows:
        builder.add(time_s, message)
    return builder.series(), builder.left_out


def _json_object(text: str) -> dict:
    """A metadata value that should hold a JSON object; {} for anything else (a foreign writer's text)."""
    try:
        value = json.loads(text)
    except ValueError:
        return {}
    return value if isinstance(value, dict) else {}


def read_log(path: Path | str) -> LogData:
    path = Path(path)
    if path.is_dir():
        raise LogError(f"{path}: is a directory, not a log file")
    if not path.is_file():
        raise LogError(f"{path}: no such log file" if not path.exists() else f"{path}: not a regular file")
    log = LogData(path)
    schemas: dict[int, str] = {}
    field_types: dict[int, dict[str, str]] = {}    #: schema id -> field -> FMI type (our schemas say it)
    channels: dict[int, str] = {}
    channel_types: dict[str, dict[str, str]] = {}
    builders: dict[str, SeriesBuilder] = {}
    unreadable: dict[str, int] = {}
    seen: dict[int, int] = {}                      #: channel id -> messages read
    scan = McapScan(path)
    for record in scan.records():
        if isinstance(record, Schema):
            schemas[record.id] = record.name
            if record.name.startswith("hexapod."):
                field_types[record.id] = _field_types(record.data)
        elif isinstance(record, Channel):
            schema = schemas.get(record.schema_id, "")
            if record.topic == EVENTS_TOPIC or (schema.startswith("hexapod.") and record.topic.count("/") == 2):
                channels[record.id] = record.topic
                channel_types[record.topic] = field_types.get(record.schema_id, {})
        elif isinstance(record, Message) and record.channel_id in channels:
            seen[record.channel_id] = seen.get(record.channel_id, 0) + 1
            topic = channels[record.channel_id]
            message = json_object_message(record.data)
            if message is None:
                unreadable[topic] = unreadable.get(topic, 0) + 1
            elif topic == EVENTS_TOPIC:
                log.events.append({"time_s": record.log_time / 1e9, **message})
            else:
                builder = builders.get(topic) or builders.setdefault(topic, SeriesBuilder(channel_types.get(topic)))
                builder.add(record.log_time / 1e9, message)
        elif isinstance(record, Metadata):
            log.metadata[record.name] = dict(record.metadata)
        elif isinstance(record, Attachment):
            log.attachments[record.name] = record.data
    log.truncated = not scan.complete
    log.damage = [str(d) for d in scan.damage] + [f"{n} message(s) on {topic} are not JSON objects; skipped"
                                                  for topic, n in unreadable.items()]
    if scan.damage and scan.message_counts:         # how much the damage cost, against the summary's counts
        log.damage += [f"{topic}: {written - seen.get(channel, 0)} of {written} messages lost"
                       for channel, topic in channels.items()
                       if (written := scan.message_counts.get(channel, 0)) > seen.get(channel, 0)]
    for topic, builder in builders.items():
        log.series[topic], left_out = builder.series(), builder.left_out
        if left_out:
            log.damage.append(f"{topic}: field(s) {', '.join(left_out)} are not numbers of one shape in every "
                              "message; left out")
    return log


def _field_types(schema: bytes) -> dict[str, str]:
    """field -> FMI type from a channel schema's `fmiType` annotations ({} for a schema without them)."""
    parsed = json_object_message(schema) or {}
    properties = parsed.get("properties")
    if not isinstance(properties, dict):
        return {}
    return {name: p["fmiType"] for name, p in properties.items()
            if isinstance(p, dict) and isinstance(p.get("fmiType"), str)}


def json_object_message(data: bytes) -> dict | None:
    """A message's JSON object, or None for anything else (not JSON, nested past the decoder, not an object)."""
    try:
        message = orjson.loads(data)
    except orjson.JSONDecodeError:
        try:
            message = json.loads(data)       # NaN and Infinity, which a foreign writer may use and orjson refuses
        except (ValueError, RecursionError):
            return None
    return message if isinstance(message, dict) else None
