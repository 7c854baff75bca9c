"""The MCAP log of a training run: one message per episode, the learner's losses, and the run's metadata.

Topics: /training/episode (return, length, mean velocity, energy, mean action, termination) and
/training/update (critic and actor loss, mean Q, every UPDATE_LOG_EVERY updates). log_time is the
simulated time the workers have covered so far (environment steps x action period), in ns.
Metadata "training" holds the scenario text, the seed, the workers and the [learning] settings.
`hexapod analyze` recognises a training log by that record and draws the learning curve.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import orjson
from mcap.records import Channel, Message, Metadata, Schema
from mcap.writer import CompressionType, Writer

from components.errors import LogError
from cosim.interrupts import deferred_interrupts
from cosim.log_reader import json_object_message
from cosim.mcap_log import git_revision, ns
from cosim.mcap_scan import McapScan
from cosim.versions import package_version
from learning.features import REWARD_TERMS

UPDATE_LOG_EVERY = 100
TRAINING_METADATA = "training"
EPISODE_TOPIC, UPDATE_TOPIC = "/training/episode", "/training/update"
#: Small chunks, each written through to the file when it closes: a killed training (SIGKILL) loses at
#: most the last few episodes (an episode record is 312-317 bytes of JSON in a real log, about 6 a chunk).
CHUNK_SIZE_BYTES = 2048

EPISODE_SCHEMA = {
    "type": "object", "title": "hexapod.training_episode", "additionalProperties": False,
    "properties": {
        "episode": {"type": "integer", "description": "episode number, from 1"},
        "worker": {"type": "integer", "description": "rollout worker that ran it"},
        "global_step": {"type": "integer", "description": "environment steps of all workers so far"},
        "return": {"type": "number", "description": "sum of the rewards (eq. 23 + Table 6 + Table 7)"},
        "steps": {"type": "integer", "description": "action periods in the episode"},
        "termination": {"type": "string", "description": "Table 7 event that ended it, or '' (length limit)"},
        "forward_velocity_cm_per_s": {"type": "number", "description": "mean forward velocity (cm/s)",
                                      "unit": "cm/s"},
        "lateral_drift_cm": {"type": "number", "description": "y displacement (cm)", "unit": "cm"},
        "abs_work_j": {"type": "number", "description": "int |tau . qdot| dt (J)", "unit": "J"},
        "heading_change_deg": {"type": "number", "description": "yaw at the end minus at the start, wrapped (deg)",
                               "unit": "deg"},
        "reward_terms": {"type": "object", "description": "each reward term summed over the episode (weighted and "
                                                          "signed; they add up to the return)",
                         "properties": {name: {"type": "number"} for name in REWARD_TERMS},
                         "required": list(REWARD_TERMS), "additionalProperties": False},
        "mean_action": {"type": "object", "description": "mean value of each action input",
                        "additionalProperties": {"type": "number"}},
        "action_spread": {"type": "object", "description": "per action input: sd, the standard deviation over the "
                                                           "episode (circular for a phase), and step_change, the "
                                                           "mean |change| between consecutive actions",
                          "additionalProperties": {
                              "type": "object", "additionalProperties": False, "required": ["sd", "step_change"],
                              "properties": {"sd": {"type": "number"}, "step_change": {"type": "number"}}}},
        "wall_s": {"type": "number", "description": "wall time since the training started (s)", "unit": "s"},
        "evaluation": {"type": "object", "description": "a greedy episode after this one (learning.evaluate_every): "
                                                        "return, forward and settled velocity, mean action, "
                                                        "action spread, lateral drift, heading change, reward "
                                                        "terms"},
    },
    "required": ["episode", "worker", "global_step", "return", "steps", "termination", "forward_velocity_cm_per_s",
                 "lateral_drift_cm", "heading_change_deg", "abs_work_j", "reward_terms", "mean_action",
                 "action_spread", "wall_s"]}
UPDATE_SCHEMA = {
    "type": "object", "title": "hexapod.training_update", "additionalProperties": False,
    "properties": {"updates": {"type": "integer"}, "critic_loss": {"type": "number"},
                   "actor_loss": {"type": "number"}, "q_mean": {"type": "number"},
                   "staleness_updates": {"type": "integer",
                                         "description": "learner updates since the acting weights were sent"}},
    "required": ["updates", "critic_loss", "actor_loss", "q_mean"]}


class TrainingLog:
    """Writes a training log; `close()` (or a with block) finishes the file on every way out."""

    def __init__(self, path: Path, metadata: dict[str, str]) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        with deferred_interrupts():
            self.path = path
            self._file = path.open("wb")
            self._writer = Writer(self._file, chunk_size=CHUNK_SIZE_BYTES, compression=CompressionType.LZ4,
                                  enable_data_crcs=True)
            self._writer.start(profile="", library=f"hexapod-cosim {package_version()}")
            self._writer.add_metadata(TRAINING_METADATA, {**metadata, "git_revision": git_revision()})
            self._episode = self._channel(EPISODE_TOPIC, EPISODE_SCHEMA)
            self._update = self._channel(UPDATE_TOPIC, UPDATE_SCHEMA)
        self._sequence = 0
        self._closed = False
        self._failed = False

    def _channel(self, topic: str, schema: dict) -> int:
        schema_id = self._writer.register_schema(schema["title"], "jsonschema", json.dumps(schema).encode())
        return self._writer.register_channel(topic, "json", schema_id)

    def _write(self, channel: int, time_s: float, message: dict) -> None:
        stamp = ns(time_s)
        try:
            self._writer.add_message(channel, stamp, orjson.dumps(message, option=orjson.OPT_SERIALIZE_NUMPY),
                                     stamp, self._sequence)
            self._file.flush()  # a chunk the writer just closed reaches the file (a no-op otherwise): SIGKILL-safe
        except OSError as error:            # a full disk: the training ends with this error
            self._failed = True
            raise LogError(f"{self.path}: the training log cannot be written ({error.strerror}); it holds the "
                           "episodes up to its last complete chunk") from None
        self._sequence += 1

    def episode(self, time_s: float, record: dict) -> None:
        self._write(self._episode, time_s, record)

    def update(self, time_s: float, record: dict) -> None:
        self._write(self._update, time_s, record)

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        failure: OSError | None = None
        with deferred_interrupts():
            try:
                if not self._failed:
                    self._writer.finish()
            except OSError as error:
                failure = error
            try:
                self._file.close()
            except OSError as error:
                failure = failure or error
        if failure is not None and not self._failed:
            raise LogError(f"{self.path}: the training log cannot be finished ({failure.strerror})")

    def __enter__(self) -> TrainingLog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@dataclass
class TrainingLogData:
    metadata: dict[str, str]
    episodes: list[dict]
    updates: list[dict]
    warnings: list[str]      #: a cut-off end, damaged chunks (what was skipped)


def is_training_log(path: Path) -> bool:
    """Whether `path` is a training log: its "training" metadata, written before the first chunk, so a
    cut-off or damaged log is still recognised (only the first records are read)."""
    if not path.is_file():
        return False
    try:
        for record in McapScan(path, verify=False).records():
            if isinstance(record, Metadata):
                return record.name == TRAINING_METADATA
            if isinstance(record, (Message, Channel, Schema)):
                return False
    except LogError:
        return False
    return False


def read_training_log(path: Path) -> TrainingLogData:
    """Every sound episode and update record of a training log, also of one cut off or damaged."""
    data = TrainingLogData({}, [], [], [])
    topics: dict[int, str] = {}
    skipped = 0
    scan = McapScan(path)
    for record in scan.records():
        if isinstance(record, Metadata) and record.name == TRAINING_METADATA:
            data.metadata = dict(record.metadata)
        elif isinstance(record, Channel):
            topics[record.id] = record.topic
        elif isinstance(record, Message) and topics.get(record.channel_id) in (EPISODE_TOPIC, UPDATE_TOPIC):
            message = json_object_message(record.data)
            episode = topics[record.channel_id] == EPISODE_TOPIC
            required = (EPISODE_SCHEMA if episode else UPDATE_SCHEMA)["required"]
            if message is None or any(key not in message for key in required):
                skipped += 1
                continue
            (data.episodes if episode else data.updates).append(message)
    if not scan.complete:
        data.warnings.append(f"{path} is cut off or its end is damaged (a training that was killed?); read up to "
                             "its last sound chunk")
    data.warnings += [f"{path}: {damage}" for damage in scan.damage]
    if skipped:
        data.warnings.append(f"{path}: {skipped} message(s) are not JSON objects with their schema's required "
                             "fields; skipped")
    return data
