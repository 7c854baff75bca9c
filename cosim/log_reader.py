"""Read a run's MCAP log back, tolerating a cut-off or damaged file.

A log whose writer died keeps every complete chunk; a damaged chunk (its CRC) is skipped and the
rest read (`cosim.mcap_scan`). `LogData.truncated` says the end (footer, summary) is missing or
damaged; `LogData.damage` says what was skipped and where. Only the channel groups (schema
`hexapod.<group>` on /<instance>/<group>) and /events are decoded; components' extra topics (/tf,
/robot_description) are left for viewers.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from mcap.records import Attachment, Channel, Message, Metadata, Schema

from components.errors import LogError
from components.hooks import InstanceSignals, Series
from cosim.channels import EVENTS_TOPIC
from cosim.mcap_scan import McapScan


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
        return self.metadata.get("scenario", {}).get("name", self.path.stem)

    def instances(self) -> dict[str, str | None]:
        """instance -> its registry entry (None for an FMU the registry did not know), from the metadata;
        for a log without that record, every topic prefix with the prefix as its entry name."""
        if "components" in self.metadata:
            return {name: _json_object(text).get("kind") for name, text in self.metadata["components"].items()}
        return {topic.split("/")[1]: topic.split("/")[1] for topic in self.series}

    def signals(self, instance: str) -> InstanceSignals:
        """The channel groups of one instance."""
        prefix = f"/{instance}/"
        described = _json_object(self.metadata.get("components", {}).get(instance, "{}"))
        return InstanceSignals(instance, self.scenario_name,
                               {t[len(prefix):]: s for t, s in self.series.items() if t.startswith(prefix)},
                               described.get("start_values", {}))


def series_from_messages(rows: list[tuple[float, dict]]) -> tuple[Series, list[str]]:
    """Stack (time, message) rows into float arrays; a row missing a field (a cut-off write) ends the series
    there. A field that is not numbers of one shape in every row (a foreign writer's) is left out, named in
    the second item."""
    names = list(rows[0][1]) if rows else []
    complete = [(t, m) for t, m in rows if all(n in m for n in names)]
    times = np.array([t for t, _ in complete])
    signals, left_out = {}, []
    for name in names:
        try:
            values = np.array([message[name] for _, message in complete])
        except (ValueError, TypeError):       # ragged
            values = None
        if values is None or values.dtype.kind not in "biuf":      # booleans and integers keep their type
            left_out.append(name)
            continue
        signals[name] = values
    return Series(times, signals), left_out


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
    channels: dict[int, str] = {}
    rows: dict[str, list[tuple[float, dict]]] = {}
    unreadable: dict[str, int] = {}
    scan = McapScan(path)
    for record in scan.records():
        if isinstance(record, Schema):
            schemas[record.id] = record.name
        elif isinstance(record, Channel):
            schema = schemas.get(record.schema_id, "")
            if record.topic == EVENTS_TOPIC or (schema.startswith("hexapod.") and record.topic.count("/") == 2):
                channels[record.id] = record.topic
        elif isinstance(record, Message) and record.channel_id in channels:
            topic = channels[record.channel_id]
            message = _message(record.data)
            if message is None:
                unreadable[topic] = unreadable.get(topic, 0) + 1
            elif topic == EVENTS_TOPIC:
                log.events.append({"time_s": record.log_time / 1e9, **message})
            else:
                rows.setdefault(topic, []).append((record.log_time / 1e9, message))
        elif isinstance(record, Metadata):
            log.metadata[record.name] = dict(record.metadata)
        elif isinstance(record, Attachment):
            log.attachments[record.name] = record.data
    log.truncated = not scan.complete
    log.damage = [str(d) for d in scan.damage] + [f"{n} message(s) on {topic} are not JSON objects; skipped"
                                                  for topic, n in unreadable.items()]
    for topic, topic_rows in rows.items():
        log.series[topic], left_out = series_from_messages(topic_rows)
        if left_out:
            log.damage.append(f"{topic}: field(s) {', '.join(left_out)} are not numbers of one shape in every "
                              "message; left out")
    return log


def _message(data: bytes) -> dict | None:
    try:
        message = json.loads(data)
    except ValueError:
        return None
    return message if isinstance(message, dict) else None
