"""Run metrics, through the components' own metric classes (registry): fed live by `hexapod run`, from the
log by `hexapod analyze`. Both see the same points (the logged ones, the last point included), so
they print the same numbers.

Live samples are copied from the sampler's buffers into preallocated rows of BATCH_SAMPLES points and
handed over as arrays when the rows are full, so the per-point cost is a few row copies and memory stays flat.
A log is fed to the accumulators in the same batches, so its sums are taken in the same order: the same
numbers to the last bit.
"""

from __future__ import annotations

import numpy as np

from components.hooks import MetricsResult, RunMetrics
from components.registry import COMPONENTS, component
from cosim.channels import Channel, Sampler
from cosim.log_reader import LogData
from cosim.system import System

#: Live samples handed to the accumulators in batches of this many points.
BATCH_SAMPLES = 512


class _InstanceFeed:
    """Batches one instance's samples for its accumulator: each read's blocks copied into preallocated rows."""

    def __init__(self, accumulator: RunMetrics, channels: dict[str, Channel], sampler: Sampler) -> None:
        self.accumulator = accumulator
        self.channels = [channels[g] for g in accumulator.groups]
        self.reader = sampler.readers[self.channels[0].component]
        self.times = np.empty(BATCH_SAMPLES)
        #: per reader block, (BATCH_SAMPLES, block size) of its type
        self.rows = [np.empty((BATCH_SAMPLES, block.size), block.dtype) for block in self.reader.blocks]
        self.count = 0

    def record(self, time_s: float) -> None:
        i = self.count
        self.times[i] = time_s
        for rows, block in zip(self.rows, self.reader.blocks, strict=True):
            rows[i] = block
        self.count = i + 1
        if self.count == BATCH_SAMPLES:
            self.flush()

    def flush(self) -> None:
        n = self.count
        if not n:
            return
        groups = {}
        for channel in self.channels:
            fields = {}
            for f in channel.fields:
                block, start, stop = self.reader.layout[f.variable.name]
                fields[f.name] = self.rows[block][:n, start:stop].reshape((n, *f.shape))
            groups[channel.group] = fields
        self.accumulator.update(self.times[:n], groups)
        self.count = 0


class LiveMetrics:
    """The metrics of every instance whose registry entry has them, fed from the sampler's reads."""

    def __init__(self, system: System, sampler: Sampler) -> None:
        self._feeds: dict[str, _InstanceFeed] = {}
        for resolved in system.components:
            entry = resolved.entry()
            if entry is None or entry.metrics is None:
                continue
            channels = {c.group: c for c in resolved.channels}
            accumulator = entry.metrics(resolved.start_values)
            if all(g in channels for g in accumulator.groups):
                self._feeds[resolved.name] = _InstanceFeed(accumulator, channels, sampler)

    @staticmethod
    def channels_needed(system: System) -> list[Channel]:
        """The channels the metrics read (a run without a log samples only these)."""
        needed = []
        for resolved in system.components:
            entry = resolved.entry()
            if entry is not None and entry.metrics is not None:
                groups = entry.metrics.groups
                needed += [c for c in resolved.channels if c.group in groups]
        return needed

    def record(self, time_s: float) -> None:
        """The sampler's last read, at `time_s` (taken at the log's nanosecond resolution, as analyze sees it)."""
        logged_time_s = round(time_s * 1e9) / 1e9
        for feed in self._feeds.values():
            feed.record(logged_time_s)

    def results(self) -> dict[str, MetricsResult]:
        """instance -> its metrics so far (instances without samples are left out)."""
        out = {}
        for name, feed in self._feeds.items():
            feed.flush()
            if feed.accumulator.samples:
                out[name] = feed.accumulator.result()
        return out


#: What a component's metrics or plots raise on channels of another shape than theirs (a foreign writer's log
#: that names one of our components): reported as a warning for that instance, the rest analysed.
FOREIGN_DATA_ERRORS = (ValueError, IndexError, KeyError, TypeError)


def log_metrics(log: LogData) -> tuple[dict[str, MetricsResult], list[str]]:
    """instance -> metrics from a log, and a warning for each instance whose groups are missing."""
    found: dict[str, MetricsResult] = {}
    warnings = []
    for instance, kind in log.instances().items():
        if kind not in COMPONENTS or component(kind).metrics is None:
            continue
        signals = log.signals(instance)
        accumulator = component(kind).metrics(signals.start_values)
        missing = [g for g in accumulator.groups if g not in signals.groups or not len(signals.groups[g])]
        if missing:
            cut = ", or the log was cut off before them" if log.truncated else ""
            warnings.append(f"{log.path}: no {kind} metrics for '{instance}' (channel(s) {', '.join(missing)} "
                            f"not logged{cut})")
            continue
        series = [signals.groups[g] for g in accumulator.groups]
        n = min(len(s) for s in series)      # a cut-off log may end mid-point
        try:
            for start in range(0, n, BATCH_SAMPLES):     # the live run's batches: its sums in the same order
                stop = min(start + BATCH_SAMPLES, n)
                accumulator.update(series[0].times_s[start:stop],
                                   {g: {name: values[start:stop] for name, values in s.fields.items()}
                                    for g, s in zip(accumulator.groups, series, strict=True)})
            found[instance] = accumulator.result()
        except FOREIGN_DATA_ERRORS as error:     # a log that names our component but is not shaped like its channels
            warnings.append(f"{log.path}: no {kind} metrics for '{instance}': its channels are not shaped as "
                            f"{kind}'s ({type(error).__name__}: {error})")
    return found, warnings
