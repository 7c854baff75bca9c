"""MCAP logging of a co-simulation: one JSON channel per signal group, the components' extra topics, metadata.

log_time is the simulation time in nanoseconds. Metadata records: "scenario" (the scenario text,
its path and seed), "run" (git revision, package versions, algorithm, step, start date) and
"components" (per instance: its registry entry, model identifier and instantiation token).
Components add attachments and topics of their own through the registry (the robot: its URDF,
/robot_description and /tf for Foxglove's 3D panel). `McapLog` is a context manager: the file is
finished properly on a normal end, on an error and on Ctrl-C; a file cut off by a crash stays
readable up to its last complete chunk (cosim/log_reader.py).
"""

from __future__ import annotations

import copy
import datetime
import json
import platform
import subprocess
from pathlib import Path

import orjson
from mcap.writer import CompressionType, Writer

from components.errors import LogError, LogExistsError
from components.hooks import Attachment
from cosim.channels import Sampler
from cosim.publisher import Publisher, ns
from cosim.system import System
from cosim.versions import package_version

#: Bytes of a message record besides its data (opcode, length, channel, sequence, two times) and its index entry.
MESSAGE_OVERHEAD_BYTES = 1 + 8 + 2 + 4 + 8 + 8 + 16
#: 256 kB chunks: a crash loses at most the last quarter megabyte of data.
CHUNK_SIZE_BYTES = 256 * 1024
#: Packages whose versions go into the "run" metadata.
RECORDED_PACKAGES = ("fmpy", "casadi", "pin", "mcap", "numpy")


def git_revision() -> str:
    """HEAD of the project's repository, with '+dirty' when the tree has changes; 'unknown' outside git."""
    root = Path(__file__).resolve().parents[1]
    try:
        revision = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True,
                                  check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root,
                               capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return revision + ("+dirty" if dirty else "")


class McapLog(Publisher):
    """Writes one run of a system to `path` (which must not exist: logs are never overwritten)."""

    def __init__(self, path: Path, system: System, algorithm: str, step_s: float) -> None:
        config = system.scenario.logging
        self.path = path
        self._sequence = 0
        self._closed = False
        self._failed = False
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            raise LogError(f"{path.parent}: the log's folder cannot be made ({error.strerror})") from None
        try:
            self._file = path.open("xb")
        except FileExistsError:
            if path.is_dir():
                raise LogError(f"{path}: is a directory (choose another --out)") from None
            raise LogExistsError(f"{path}: exists already; logs are never overwritten (choose another --out)") from None
        except OSError as error:
            raise LogError(f"{path}: the log cannot be written ({error.strerror})") from None
        compression = {"lz4": CompressionType.LZ4, "zstd": CompressionType.ZSTD,
                       "none": CompressionType.NONE}[config.compression]
        try:
            self._writer = Writer(self._file, chunk_size=CHUNK_SIZE_BYTES, compression=compression,
                                  enable_data_crcs=True)
            self._writer.start(profile="", library=f"hexapod-cosim {package_version()}")
            self._metadata(system, algorithm, step_s)
            self._publish_topics(system)
        except BaseException:
            self._file.close()
            path.unlink(missing_ok=True)
            raise

    # ------------------------------------------------------------------ setup

    def _register(self, topic: str, schema_name: str, schema: dict) -> int:
        schema_id = self._writer.register_schema(schema_name, "jsonschema", json.dumps(schema).encode())
        return self._writer.register_channel(topic, "json", schema_id)

    def _metadata(self, system: System, algorithm: str, step_s: float) -> None:
        scenario = system.scenario
        self._writer.add_metadata("scenario", {"name": scenario.name, "path": str(scenario.path),
                                               "seed": str(scenario.seed), "text": scenario.text})
        self._writer.add_metadata("run", {
            "git_revision": git_revision(), "hexapod_cosim": package_version(), "python": platform.python_version(),
            "algorithm": algorithm, "step_s": repr(step_s),
            "started": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
            **{f"version_{name}": package_version(name) for name in RECORDED_PACKAGES}})
        self._writer.add_metadata("components", {
            c.name: json.dumps({"kind": c.kind, "model_identifier": c.model_identifier, "token": c.token,
                                "fmu": str(c.fmu_path), "start_values": c.start_values}) for c in system.components})

    # ------------------------------------------------------------------ writing

    def _attach(self, attachment: Attachment) -> None:
        self._writer.add_attachment(0, 0, attachment.name, attachment.media_type, attachment.data)

    def _write(self, channel_id: int, time_s: float, message: object) -> None:
        stamp = ns(time_s)
        try:
            self._writer.add_message(channel_id, stamp, orjson.dumps(message, option=orjson.OPT_SERIALIZE_NUMPY),
                                     stamp, self._sequence)
        except OSError as error:            # a full disk, a file size limit: the run ends with this error
            self._failed = True
            raise LogError(f"{self.path}: the log cannot be written at t = {time_s:.3f} s ({error.strerror}); it "
                           "holds the run up to its last complete chunk (hexapod analyze reads it)") from None
        self._sequence += 1

    def point_bytes(self, time_s: float, sampler: Sampler) -> float:
        """Uncompressed bytes one logged point adds (its messages' JSON and record headers; the extra topics
        averaged over their decimation), from the sampler's last read: for the log's expected size."""
        def size(message: object) -> int:
            return len(orjson.dumps(message, option=orjson.OPT_SERIALIZE_NUMPY)) + MESSAGE_OVERHEAD_BYTES

        channels = sum(size(sampler.message(channel)) for channel in self.channels)
        # a shallow copy of each stream is asked: a stream keeps state (the /tf one sends its fixed links at its
        # first message), which the probe must leave as it found it
        extras = (size(m) for _, instance, topic in self._streams
                  if (m := copy.copy(topic.message)(sampler.views(instance), time_s)) is not None)
        return channels + sum(extras) / self.transforms_decimation

    def close(self) -> None:
        """Finish the file (summary, index, footer); safe to call twice."""
        if self._closed:
            return
        self._closed = True
        failure: OSError | None = None
        try:
            if not self._failed:            # after a failed write the file ends where the disk did
                self._writer.finish()
        except OSError as error:
            failure = error
        try:
            self._file.close()
        except OSError as error:
            failure = failure or error
        if failure is not None and not self._failed:
            raise LogError(f"{self.path}: the log cannot be finished ({failure.strerror}); it holds the run up to "
                           "its last complete chunk (hexapod analyze reads it)")

    def __enter__(self) -> McapLog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
