"""A run served live to Foxglove over its WebSocket protocol (foxglove-sdk): `hexapod run --live [--port P]`.

The same topics and JSON Schemas as the run's log (`cosim/publisher.py`), on localhost by default. A message is
built only while a client subscribes to its channel, so with no client connected the run pays a check per topic
and point (the bench measures it). The messages sent once at the start (the robot's /robot_description) are sent
again to each client that subscribes later.
"""

from __future__ import annotations

import threading

import orjson

from components.errors import HexapodError
from components.hooks import Message
from cosim.publisher import Publisher, ns
from cosim.system import System

DEFAULT_PORT = 8765          #: Foxglove's default for "Open connection"


class LiveView(Publisher):
    """A WebSocket server with the system's topics; `close` stops it (safe to call twice)."""

    def __init__(self, system: System, host: str = "127.0.0.1", port: int = DEFAULT_PORT) -> None:
        import foxglove

        self._foxglove = foxglove
        self._context = foxglove.Context()
        self._channels: list[foxglove.Channel] = []
        #: the SDK's channel id -> (our channel id, log time, message) of each message sent once
        self._once_messages: dict[int, tuple[int, int, bytes]] = {}
        self._lock = threading.Lock()
        view = self

        class _Listener(foxglove.ServerListener):
            def on_subscribe(self, client: object, channel: object) -> None:   # the server's thread
                view._resend_once(channel.id)

        try:
            self._server = foxglove.start_server(name=f"hexapod {system.scenario.name}", host=host, port=port,
                                                 context=self._context, server_listener=_Listener())
        except RuntimeError as error:
            raise HexapodError(f"--live: cannot serve on {host}:{port} ({error}); choose another --port") from None
        self._closed = False
        self._publish_topics(system)

    @property
    def port(self) -> int:
        """The port it listens on (the one chosen when it was given 0)."""
        return self._server.port

    @property
    def url(self) -> str:
        return f"ws://127.0.0.1:{self.port}"

    def _register(self, topic: str, schema_name: str, schema: dict) -> int:
        channel = self._foxglove.Channel(topic, schema=self._foxglove.Schema(
            name=schema_name, encoding="jsonschema", data=orjson.dumps(schema)), message_encoding="json",
            context=self._context)
        self._channels.append(channel)
        return len(self._channels) - 1

    def _active(self, channel_id: int) -> bool:
        return self._channels[channel_id].has_sinks()

    def _write(self, channel_id: int, time_s: float, message: object) -> None:
        self._channels[channel_id].log(orjson.dumps(message, option=orjson.OPT_SERIALIZE_NUMPY), log_time=ns(time_s))

    def _once(self, channel_id: int, time_s: float, message: Message) -> None:
        with self._lock:
            self._once_messages[self._channels[channel_id].id()] = (channel_id, ns(time_s), orjson.dumps(message))

    def _resend_once(self, foxglove_channel_id: int) -> None:
        with self._lock:
            kept = self._once_messages.get(foxglove_channel_id)
        if kept is not None:
            channel_id, stamp, data = kept
            self._channels[channel_id].log(data, log_time=stamp)

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._server.stop()

    def __enter__(self) -> LiveView:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
