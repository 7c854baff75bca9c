"""Run metrics, through the components' own metric classes (registry): fed live by `hexapod run`, from the
log by `hexapod analyze`. Both see the same points (the logged ones, the last point included), so
they print the same numbers.

Live samples are kept as raw copies of the sampler's buffers for at most BATCH_SAMPLES points and
then handed over as arrays, so the per-point cost is a few buffer copies and memory stays flat.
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
    """Batches one instance's samples for its accumulator."""

    def __init__(self, accumulator: RunMetrics, channels: dict[str, Channel], sampler: Sampler) -> None:
        self.accumulator = accumulator
        self.channels = [channels[g] for g in accumulator.groups]
        self.reader = sampler.readers[self.channels[0].component]
        self.times: list[float] = []
        self.rows: list[list[np.ndarray]] = [[] for _ in self.reader.blocks]

    def record(self, time_s: float) -> None:
        self.times.append(time_s)
        for rows, block in zip(self.rows, self.reader.blocks, strict=True):
            rows.append(block.copy())
        if len(self.times) >= BATCH_SAMPLES:
            self.flush()

    def flush(self) -> None:
        if not self.times:
            return
        n = len(self.times)
        stacked = [np.array(rows) for rows in self.rows]
        groups = {}
        for channel in self.channels:
            fields = {}
            for f in channel.fields:
                block, start, stop = self.reader.layout[f.variable.name]
                fields[f.name] = stacked[block][:, start:stop].reshape((n, *f.shape))
            groups[channel.group] = fields
        self.accumulator.update(np.array(self.times), groups)
        self.times.clear()
        for rows in self.rows:
            rows.clear()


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
            accumulator.update(series[0].times_s[:n], {g: {name: values[:n] for name, values in s.fields.items()}
                                                       for g, s in zip(accumulator.groups, series, strict=True)})
            found[instance] = accumulator.result()
        except FOREIGN_DATA_ERRORS as error:     # a log that names our component but is not shaped like its channels
            warnings.append(f"{log.path}: no {kind} metrics for '{instance}': its channels are not shaped as "
                            f"{kind}'s ({type(error).__name__}: {error})")
    return found, warnings
