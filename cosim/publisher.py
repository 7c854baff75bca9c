"""What a run publishes, once for every sink: one JSON channel per signal group (`cosim/channels.py`), /events,
and the components' extra topics (registry `log_extras`: the robot's URDF and /tf), each with its JSON Schema.

A sink subclasses `Publisher` and says how a topic is registered and a message written: `McapLog` into an MCAP
file, `LiveView` to Foxglove's WebSocket server. The topics, their selection by `logging.channels` and the
decimation of the extra topics are decided here, so the log and the live view carry the same topics and schemas.
"""

from __future__ import annotations

from collections.abc import Iterable

from components.hooks import Attachment, ExtraTopic, Message
from cosim.channels import EVENT_SCHEMA, EVENTS_CHANNEL, EVENTS_TOPIC, Channel, Sampler, json_schema
from cosim.master import MasterEvent
from cosim.system import System


def ns(time_s: float) -> int:
    """Seconds to integer nanoseconds (MCAP's and Foxglove's log_time)."""
    return int(round(time_s * 1e9))


class Publisher:
    """The run's topics on one sink. `_register`, `_write` (and `_attach`, `_active`) are the sink's."""

    def _publish_topics(self, system: System) -> None:
        """Register every topic the scenario's `logging.channels` selects and write the ones sent once."""
        config = system.scenario.logging
        self.transforms_decimation = config.transforms_decimation
        self._points = 0
        wanted = set(config.channels) if config.channels is not None else None
        self.channels: list[Channel] = [c for resolved in system.components for c in resolved.channels
                                        if wanted is None or c.group in wanted]
        self._channel_ids = [self._register(c.topic, c.schema_name, json_schema(c)) for c in self.channels]
        self._events = (self._register(EVENTS_TOPIC, "hexapod.event", EVENT_SCHEMA)
                        if wanted is None or EVENTS_CHANNEL in wanted else None)
        self._streams: list[tuple[int, str, ExtraTopic]] = []
        start_s = system.scenario.experiment.start_s
        for resolved in system.components:
            entry = resolved.entry()
            if entry is None or entry.log_extras is None:
                continue
            extras = entry.log_extras(resolved.name, resolved.fmu_path)
            topics = [t for t in extras.topics if wanted is None or t.channel in wanted]
            if not topics:
                continue
            for attachment in extras.attachments:
                self._attach(attachment)
            for topic in topics:
                channel_id = self._register(topic.topic, topic.schema_name, topic.schema)
                if topic.once is not None:
                    self._once(channel_id, start_s, topic.once)
                if topic.message is not None:
                    self._streams.append((channel_id, resolved.name, topic))

    def stream_variables(self) -> dict[str, tuple[str, ...]]:
        """instance -> the variables the extra topics need at each logged point (for the Sampler)."""
        needed: dict[str, tuple[str, ...]] = {}
        for _, instance, topic in self._streams:
            needed[instance] = tuple(dict.fromkeys((*needed.get(instance, ()), *topic.variables)))
        return needed

    def write_point(self, time_s: float, sampler: Sampler) -> None:
        """Publish one communication point from the sampler's last read: every channel, and the extra topics at
        every `transforms_decimation`-th point (a message no sink listens to is not even built)."""
        for channel_id, channel in zip(self._channel_ids, self.channels, strict=True):
            if self._active(channel_id):
                self._write(channel_id, time_s, sampler.message(channel))
        if self._points % self.transforms_decimation == 0:
            for channel_id, instance, topic in self._streams:
                if self._active(channel_id):
                    message = topic.message(sampler.views(instance), time_s)
                    if message is not None:
                        self._write(channel_id, time_s, message)
        self._points += 1

    def events(self, events: Iterable[MasterEvent]) -> None:
        for event in events:
            if self._events is not None:
                self._write(self._events, event.time_s, {"kind": event.kind, "component": event.component,
                                                         "detail": event.detail})

    # ------------------------------------------------------------------ the sink's

    def _register(self, topic: str, schema_name: str, schema: dict) -> int:
        raise NotImplementedError

    def _write(self, channel_id: int, time_s: float, message: object) -> None:
        raise NotImplementedError

    def _once(self, channel_id: int, time_s: float, message: Message) -> None:
        """A message sent once at the start (a sink whose listeners come later keeps it for them)."""
        self._write(channel_id, time_s, message)

    def _attach(self, attachment: Attachment) -> None:
        """A file stored with the run (a sink without attachments ignores it)."""

    def _active(self, channel_id: int) -> bool:
        """Whether anything listens to the channel now (a file always does)."""
        return True
