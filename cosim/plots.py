"""Plots of one or several run logs (PNG): each component's own plots (registry), and for an FMU the
registry does not know, its scalar outputs against time."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from components.hooks import InstanceSignals
from components.plotting import plt, save
from components.registry import COMPONENTS, GENERIC_GROUP, component
from cosim.log_reader import LogData
from cosim.metrics import FOREIGN_DATA_ERRORS

#: At most this many scalar fields in one generic plot.
MAX_GENERIC_FIELDS = 12


def plot_generic(signals: InstanceSignals, out: Path) -> list[Path]:
    """The scalar number and Boolean fields of an unknown FMU's output channel against time, MAX_GENERIC_FIELDS
    to a figure (`<instance>_outputs.png`, then `_outputs_2.png`, ...); String and Binary fields are not drawn."""
    series = signals.groups.get(GENERIC_GROUP)
    if series is None or not len(series):
        return []
    scalars = [name for name, values in series.fields.items() if values.ndim == 1 and values.dtype.kind in "biuf"]
    paths = []
    for first in range(0, len(scalars), MAX_GENERIC_FIELDS):
        names = scalars[first:first + MAX_GENERIC_FIELDS]
        figure, axes = plt.subplots(len(names), 1, figsize=(10, 1.8 * len(names) + 1), sharex=True, squeeze=False)
        for axis, name in zip(axes[:, 0], names, strict=True):
            axis.plot(series.times_s, series[name].astype(float))
            axis.set(ylabel=name)
        axes[-1, 0].set(xlabel="t (s)")
        part = first // MAX_GENERIC_FIELDS + 1
        axes[0, 0].set_title(f"{signals.instance}: outputs" + (f" ({part})" if len(scalars) > MAX_GENERIC_FIELDS
                                                                 else ""))
        paths.append(save(figure, out / f"{signals.instance}_outputs{f'_{part}' if part > 1 else ''}.png"))
    return paths


def plot_all(logs: list[LogData], out: Path, warnings: list[str] | None = None) -> list[Path]:
    """Every plot the logs have data for, per kind of component (overlays where a kind plots several runs); a kind
    whose channels are not shaped as its plots need (a foreign log) is left out, said in `warnings`."""
    out.mkdir(parents=True, exist_ok=True)
    by_kind: dict[str, list[InstanceSignals]] = {}
    paths: list[Path | None] = []
    for log in logs:
        instances = {instance: (kind, log.signals(instance)) for instance, kind in log.instances().items()}
        markers = tuple(sorted((m for kind, signals in instances.values() if kind in COMPONENTS
                                and component(kind).markers is not None for m in component(kind).markers(signals)),
                               key=lambda m: m.time_s))
        for kind, signals in instances.values():
            signals = dataclasses.replace(signals, markers=markers)
            if kind in COMPONENTS and component(kind).plots is not None:
                by_kind.setdefault(kind, []).append(signals)
            elif log is logs[0]:
                paths += plot_generic(signals, out)
    for kind, runs in by_kind.items():
        try:
            paths += component(kind).plots(runs, out)
        except FOREIGN_DATA_ERRORS as error:
            (warnings if warnings is not None else []).append(
                f"no {kind} plots: the channels are not shaped as {kind}'s ({type(error).__name__}: {error})")
    return [p for p in paths if p is not None]
