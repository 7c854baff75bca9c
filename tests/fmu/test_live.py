"""`hexapod run --live`: the run served to Foxglove over its WebSocket protocol (foxglove-sdk), checked with a
plain WebSocket client speaking that protocol (`websockets`): the log's topics are advertised, /tf and a channel
group arrive as messages that validate against their advertised schemas, /robot_description reaches a client
that subscribes after the start."""

from __future__ import annotations

import json
import struct
import threading
import time

import jsonschema
import pytest
from websockets.sync.client import connect

from components.errors import HexapodError
from components.robot.channels import FRAME_TRANSFORMS_SCHEMA
from cosim.live import LiveView
from cosim.run import run_scenario
from cosim.scenario import load_scenario
from cosim.system import resolve

#: The WebSocket subprotocol of foxglove-sdk 0.30's server (the Foxglove app speaks it).
SUBPROTOCOL = "foxglove.sdk.v1"
MESSAGE_DATA = 1                  #: binary opcode: subscription id (u32), log time (u64 ns), payload


@pytest.fixture(scope="module")
def system(cpg_fmu_path, robot_fmu_path):  # noqa: ANN201 - a System
    return resolve(load_scenario("scenarios/tripod_flat.toml"))


#: Longer than any client takes on a busy machine (at 40x real time, 7 hours): the client's stop ends the run.
LONG_S = 1e6


def _advertised(ws: object, topics: set[str], deadline: float) -> dict[str, dict]:
    channels: dict[str, dict] = {}
    while not topics <= set(channels) and time.monotonic() < deadline:
        message = json.loads(ws.recv(timeout=5))
        if message.get("op") == "advertise":
            channels.update({c["topic"]: c for c in message["channels"]})
    return channels


def test_a_client_sees_the_logs_topics_and_valid_messages_while_the_run_goes(system):
    wanted = {"/tf", "/robot/base", "/robot_description"}
    stop, received = threading.Event(), {}
    with LiveView(system, port=0) as live:
        runner = threading.Thread(target=lambda: received.setdefault("result", run_scenario(
            system, LONG_S, log=False, live=live, controller=lambda master: stop.is_set())))
        runner.start()
        try:
            with connect(live.url, subprotocols=[SUBPROTOCOL]) as ws:
                deadline = time.monotonic() + 30
                channels = _advertised(ws, wanted, deadline)
                assert set(channels) == {c.topic for c in live.channels} | {"/events", "/tf", "/robot_description"}
                ids = {topic: n for n, topic in enumerate(sorted(wanted), start=1)}
                ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                    {"id": ids[t], "channelId": channels[t]["id"]} for t in wanted]}))
                got: dict[str, list] = {t: [] for t in wanted}
                by_id = {n: t for t, n in ids.items()}
                while (len(got["/tf"]) < 3 or len(got["/robot/base"]) < 3 or not got["/robot_description"]) \
                        and time.monotonic() < deadline:
                    frame = ws.recv(timeout=5)
                    if isinstance(frame, bytes) and frame[0] == MESSAGE_DATA:
                        subscription, stamp_ns = struct.unpack_from("<IQ", frame, 1)
                        got[by_id[subscription]].append((stamp_ns, json.loads(frame[13:])))
        finally:
            stop.set()
            runner.join(timeout=60)
    assert len(got["/tf"]) >= 3 and len(got["/robot/base"]) >= 3, {t: len(v) for t, v in got.items()}
    for topic in ("/tf", "/robot/base"):
        schema = json.loads(channels[topic]["schema"])
        for _, message in got[topic]:
            jsonschema.validate(message, schema)
    for _, message in got["/tf"]:
        jsonschema.validate(message, FRAME_TRANSFORMS_SCHEMA)
    stamps = [stamp for stamp, _ in got["/robot/base"]]
    assert stamps == sorted(stamps) and stamps[-1] > stamps[0]              # simulation time, advancing
    assert "<robot" in got["/robot_description"][0][1]["data"]               # sent again to a late subscriber
    assert received["result"].simulated_s < LONG_S                          # it ran until the client was done


def test_a_port_in_use_is_a_clear_error(system):
    with LiveView(system, port=0) as first:
        with pytest.raises(HexapodError, match=f"cannot serve on 127.0.0.1:{first.port}.*choose another --port"):
            LiveView(system, port=first.port)


def test_run_live_as_a_user_types_it(cpg_fmu_path, robot_fmu_path):
    from tests.helpers import hexapod

    done = hexapod("run", "scenarios/tripod_flat.toml", "--live", "--port", "0", "--stop-time", "0.5", "--no-log")
    assert done.returncode == 0, done.stderr
    assert "live view: ws://127.0.0.1:" in done.stderr
    bad = hexapod("run", "scenarios/tripod_flat.toml", "--live", "--port", "70000", "--no-log")
    assert bad.returncode == 1 and "a port is 0 to 65535" in bad.stderr


class _Recorder:
    """A sink like the live view: what reaches it."""

    def __init__(self) -> None:
        self.times_s: list[float] = []
        self.received: list[object] = []

    def stream_variables(self) -> dict[str, tuple[str, ...]]:
        return {}

    def write_point(self, time_s: float, sampler: object) -> None:
        self.times_s.append(time_s)

    def events(self, events: object) -> None:
        self.received += list(events)


def test_the_live_view_gets_an_early_ends_last_point_and_a_failures_event(system, tmp_path):
    from cosim.log_reader import read_log

    live = _Recorder()
    result = run_scenario(system, 1.0, tmp_path / "early.mcap", live=live,
                          controller=lambda master: master.step_index == 7)      # off the 2-step decimation grid
    logged = read_log(result.log_path).series["/robot/base"].times_s
    assert live.times_s[-1] == pytest.approx(0.07) and len(live.times_s) == len(logged)
    assert live.times_s == pytest.approx(list(logged), abs=1e-9)

    def fails(master: object) -> bool:
        if master.step_index == 5:
            raise RuntimeError("a controller's bug")
        return False

    live = _Recorder()
    with pytest.raises(RuntimeError):
        run_scenario(system, 1.0, tmp_path / "failed.mcap", live=live, controller=fails)
    assert [(e.kind, e.detail) for e in live.received] == [("error", "a controller's bug")]
    logged = read_log(tmp_path / "failed.mcap").events                        # and the log has it too
    assert [(e["kind"], e["detail"]) for e in logged] == [("error", "a controller's bug")]
