"""Run a scenario: the master, the MCAP log and the metrics, with progress and a clean end on every path."""

from __future__ import annotations

import datetime
import math
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from components.errors import HexapodError, LogError, LogExistsError, MasterError
from components.hooks import MetricsResult
from cosim.channels import Sampler
from cosim.interrupts import StopRequests, deferred_interrupts, exit_code
from cosim.master import Master, MasterEvent
from cosim.mcap_log import McapLog
from cosim.metrics import LiveMetrics
from cosim.publisher import Publisher
from cosim.scenario import MAX_COMMUNICATION_STEPS, Experiment
from cosim.system import System

#: Progress is reported every this many communication steps (a redraw costs more than a step).
PROGRESS_EVERY_STEPS = 25
#: Default log names get a counter appended when the name is taken (by another run of the same second).
MAX_NAME_ATTEMPTS = 1000
#: A run whose log is expected to be larger is refused unless asked (`hexapod run --large-log`): the default
#: logging of tripod_flat writes 146 kB per simulated second (LZ4), so 10 GB is about 19 h of it.
MAX_LOG_BYTES = 10e9
#: Bytes written per logged point over `McapLog.point_bytes` of the run's first point: a fitted factor, not a
#: compression ratio (the first point, at rest, under-estimates later ones by about a fifth; the records and
#: indexes add only 1.5 %). Fitted per point on 2 s against 8 s runs of tripod_flat and hill_course_supervised,
#: default channels: 0.57-0.62 (LZ4), 0.33-0.36 (zstd), 1.20-1.22 (none); tests/fmu/test_log_size.py holds the
#: estimate within 25 % on three scenarios, tripod_soft_sand not among those fitted.
LOG_SIZE_FACTOR = {"lz4": 0.60, "zstd": 0.35, "none": 1.21}


def expected_log_bytes(point_bytes: float, stop: StopTime, decimation: int, compression: str) -> float:
    """About how large a run's log will be: `point_bytes` (McapLog.point_bytes) at every logged point."""
    return point_bytes * (stop.n_steps // decimation + 1) * LOG_SIZE_FACTOR[compression]


def size_text(size_bytes: float) -> str:
    """1.52e11 -> '152 GB', 3.05e6 -> '3.05 MB' (decimal units, as disks are sold)."""
    for unit, scale in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if size_bytes >= scale:
            return f"{size_bytes / scale:.3g} {unit}"
    return f"{size_bytes:.0f} B"


def _check_log_size(writer: McapLog, expected: float, max_log_bytes: float | None) -> None:
    """LogError (after removing the empty log) if the log would pass `max_log_bytes` or the disk's free space."""
    free = shutil.disk_usage(writer.path.parent).free
    problem = (f"more than the {size_text(max_log_bytes)} a run may log without --large-log"
               if max_log_bytes is not None and expected > max_log_bytes else
               f"more than the {size_text(free)} free on its disk" if expected > free else None)
    if problem is None:
        return
    writer.close()
    writer.path.unlink(missing_ok=True)
    raise LogError(f"{writer.path}: the log would be about {size_text(expected)}, {problem}; shorten the run, log "
                   "fewer channels or raise logging.decimation, or run with --no-log")


@dataclass(frozen=True)
class RunResult:
    metrics: dict[str, MetricsResult]       #: instance -> metrics, for the instances whose component has them
    log_path: Path | None
    wall_s: float                           #: the stepping loop (with sampling and logging)
    simulated_s: float
    setup_s: float = 0.0                    #: instantiating the FMUs and opening the log
    events: tuple[MasterEvent, ...] = field(default=())   #: rollbacks and other master events of the run

    @property
    def real_time_factor(self) -> float:
        return self.simulated_s / self.wall_s if self.wall_s > 0 else float("inf")

    @property
    def main_metrics(self) -> MetricsResult | None:
        """The first instance's metrics (the robot's in the shipped scenarios), or None."""
        return next(iter(self.metrics.values()), None)


@dataclass(frozen=True)
class StopTime:
    """Where a run stops on the communication grid."""

    n_steps: int
    stop_s: float
    requested_s: float

    @property
    def moved(self) -> bool:
        """The requested stop time was off the grid and moved up to the next communication point."""
        return not math.isclose(self.stop_s, self.requested_s, rel_tol=0, abs_tol=1e-12 + 1e-9 * abs(self.stop_s))


def stop_on_grid(experiment: Experiment, stop_s: float | None) -> StopTime:
    """The communication point at or just after `stop_s` (default: the scenario's stop)."""
    requested = experiment.stop_s if stop_s is None else stop_s
    if not math.isfinite(requested) or requested <= experiment.start_s:
        raise HexapodError(f"stop time {requested} s must be finite and after the scenario's start time "
                           f"{experiment.start_s} s")
    steps = (requested - experiment.start_s) / experiment.step_s
    if steps > MAX_COMMUNICATION_STEPS:
        raise HexapodError(f"stop time {requested} s means {steps:.3g} communication steps; at most "
                           f"{MAX_COMMUNICATION_STEPS:.0e} are allowed (split the run)")
    n = max(1, math.ceil(steps - 1e-9))
    return StopTime(n, experiment.start_s + n * experiment.step_s, requested)


def default_log_path(system: System, attempt: int = 0) -> Path:
    """logs/<scenario>-<UTC time>[-<attempt>].mcap (the scenario's logging directory, relative to the working
    directory)."""
    stamp = datetime.datetime.now(datetime.UTC).strftime("%Y%m%dT%H%M%SZ")
    suffix = f"-{attempt}" if attempt else ""
    return Path(system.scenario.logging.directory) / f"{system.scenario.name}-{stamp}{suffix}.mcap"


def open_log(system: System, master: Master, log_path: Path | None) -> McapLog:
    """A new log at `log_path`, or at the first free default name; never overwrites a file."""
    if log_path is not None:
        return McapLog(log_path, system, master.algorithm, master.step_s)
    for attempt in range(MAX_NAME_ATTEMPTS):
        try:
            return McapLog(default_log_path(system, attempt), system, master.algorithm, master.step_s)
        except LogExistsError:          # taken: the next name; anything else (a read-only folder) is the error
            continue
    raise LogError(f"no free log name in {system.scenario.logging.directory} after {MAX_NAME_ATTEMPTS} tries")


class Interrupted(Exception):  # noqa: N818 - a signal, not an error
    """The run was stopped by Ctrl-C; carries what was done."""

    def __init__(self, time_s: float, log_path: Path | None) -> None:
        super().__init__(f"interrupted at t = {time_s:.3f} s")
        self.time_s, self.log_path = time_s, log_path


def run_scenario(system: System, stop_s: float | None = None, log_path: Path | None = None, log: bool = True,
                 progress: Callable[[float], None] | None = None,
                 controller: Callable[[Master], bool] | None = None, max_log_bytes: float | None = MAX_LOG_BYTES,
                 on_log_size: Callable[[float], None] | None = None, live: Publisher | None = None) -> RunResult:
    """Run from the scenario's start to `stop_s` (default: its stop time, moved up to the grid); log to
    `log_path` (default: a new name in logs/) if `log`. `controller(master)` is called at every
    communication point before the step (after it is logged): it may set inputs, and True ends the run there.
    A controller with a `step_failed(master, error)` method that returns True ends the run at a failed step
    (a MasterError) as a regular, logged end, the failure recorded as an event, instead of raising.

    The log is finished on every way out, with every master event; Ctrl-C raises Interrupted after
    closing it. Before the first step the log's size is estimated (`on_log_size(bytes)` hears it): past
    `max_log_bytes` (None: no bound) or the disk's free space the run is refused, and its empty log removed.
    `live` (a LiveView) publishes every logged point and event as the run goes, log or not."""
    stop = stop_on_grid(system.scenario.experiment, stop_s)
    log = log and system.scenario.logging.enabled
    decimation = system.scenario.logging.decimation
    setup_started = time.perf_counter()
    with Master(system, stop_s=stop.stop_s) as master:
        writer: McapLog | None = None
        live_only: list[Publisher] = [live] if live is not None else []
        sinks = live_only                                                # where points and events go
        try:
            with deferred_interrupts():
                writer = open_log(system, master, log_path) if log else None
            sinks = [s for s in (writer, live) if s is not None]
            channels = ([c for r in system.components for c in r.channels] if sinks
                        else LiveMetrics.channels_needed(system))      # without a log, what the metrics read
            streams: dict[str, tuple[str, ...]] = {}
            for sink in sinks:
                for instance, names in sink.stream_variables().items():
                    streams[instance] = tuple(dict.fromkeys((*streams.get(instance, ()), *names)))
            sampler = Sampler(master.instances, channels, streams or None)
            if writer:
                sampler.read()
                expected = expected_log_bytes(writer.point_bytes(master.time_s, sampler), stop, decimation,
                                              system.scenario.logging.compression)
                if on_log_size:
                    on_log_size(expected)
                try:
                    _check_log_size(writer, expected, max_log_bytes)
                except LogError:
                    writer = None                  # closed and removed: nothing of the run is in it
                    sinks = live_only
                    raise
            metrics = LiveMetrics(system, sampler)
            started = time.perf_counter()
            events: list[MasterEvent] = []
            with StopRequests() as stops:     # Ctrl-C and SIGTERM act between two steps, not inside a write
                while True:
                    at_end = master.step_index >= stop.n_steps
                    if master.step_index % decimation == 0 or at_end:     # the last point always: run = analyze
                        sampler.read()
                        metrics.record(master.time_s)
                        for sink in sinks:
                            sink.write_point(master.time_s, sampler)
                    if master.events:
                        events += master.events
                        for sink in sinks:
                            sink.events(master.events)
                        master.events.clear()
                    if progress and master.step_index % PROGRESS_EVERY_STEPS == 0:
                        progress(master.time_s)
                    if at_end or (controller is not None and controller(master) and _logged_end(master, sampler,
                                                                                                   metrics, sinks)):
                        break
                    if stops.received is not None:
                        raise KeyboardInterrupt
                    try:
                        master.step()
                    except MasterError as error:
                        if not _controller_takes(controller, master, error):
                            raise
                        last = MasterEvent(master.time_s, "error", error.component, str(error))
                        events += [*master.events, last]
                        _flush_events(sinks, master, last)
                        _logged_end(master, sampler, metrics, sinks)
                        break
                if stops.received is not None:         # came during the last step: the run still stops on it
                    raise KeyboardInterrupt
            wall = time.perf_counter() - started
        except KeyboardInterrupt:
            with deferred_interrupts():        # a second signal cannot cut the event's write
                _flush_events(sinks, master, MasterEvent(master.time_s, "interrupted", "master",
                                                          "SIGTERM" if exit_code() == 143 else "Ctrl-C"))
            raise Interrupted(master.time_s, writer.path if writer else None) from None
        except Exception as error:
            _flush_events(sinks, master, MasterEvent(master.time_s, "error", getattr(error, "component", "master"),
                                                     str(error)))
            if writer:
                error.add_note(f"log closed: {writer.path}")
            raise
        finally:
            if writer:
                with deferred_interrupts():
                    writer.close()
        if progress:
            progress(master.time_s)
        simulated = master.time_s - system.scenario.experiment.start_s
    return RunResult(metrics.results(), writer.path if writer else None, wall, simulated,
                     started - setup_started, tuple(events))


def run_summary(system: System, result: RunResult) -> dict:
    """The JSON summary of a run (`hexapod run --json`): `metrics` of the first instance that has them, every
    instance's under `components`, the master's events, and the run's timings and log."""
    main = result.main_metrics
    return {"scenario": system.scenario.name, "scenario_path": str(system.scenario.path),
            "log": str(result.log_path) if result.log_path else None, "simulated_s": result.simulated_s,
            "wall_s": result.wall_s, "setup_s": result.setup_s, "real_time_factor": result.real_time_factor,
            "metrics": main.as_dict() if main else None,
            "components": {name: m.as_dict() for name, m in result.metrics.items()},
            "events": [{"time_s": e.time_s, "kind": e.kind, "component": e.component, "detail": e.detail}
                       for e in result.events]}


def _controller_takes(controller: Callable[[Master], bool] | None, master: Master, error: MasterError) -> bool:
    """Whether the controller ends the run on this failed step itself (its optional `step_failed(master, error)`
    returns True: a learner's episode ends there), instead of the run failing."""
    step_failed = getattr(controller, "step_failed", None)
    return step_failed is not None and bool(step_failed(master, error))


def _logged_end(master: Master, sampler: Sampler, metrics: LiveMetrics, sinks: list[Publisher]) -> bool:
    """A controller ends the run early: its last point is logged (and served live) like the regular last point
    (run = analyze)."""
    if master.step_index % master.system.scenario.logging.decimation:
        sampler.read()
        metrics.record(master.time_s)
        for sink in sinks:
            sink.write_point(master.time_s, sampler)
    return True


def _flush_events(sinks: list[Publisher], master: Master, last: MasterEvent) -> None:
    """The master's pending events (rollbacks before a failure) and the final one, into the log and the live
    view."""
    for sink in sinks:
        sink.events([*master.events, last])
    master.events.clear()
