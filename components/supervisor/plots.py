"""Plot of the supervisor's logged signals: its inputs as it filtered them, and the gait it chose."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from components.hooks import InstanceSignals
from components.plotting import plt, save
from components.supervisor.criterion import GAIT_NAMES, MODE_NAMES


def plot_supervisor(signals: InstanceSignals, out: Path) -> Path | None:
    """Velocity and pitch (raw and filtered) with the gait changes marked, and the gait and steer over time."""
    series = signals.groups.get("supervisor")
    if series is None or len(series.times_s) == 0:
        return None
    t = series.times_s
    gait = np.asarray(series["gait"]).astype(int)
    changes = t[1:][np.diff(gait) != 0]
    figure, axes = plt.subplots(3, 1, figsize=(11, 8), sharex=True)
    axes[0].plot(t, np.asarray(series["velocity"]) * 100, lw=0.5, alpha=0.5, label="velocity")
    axes[0].plot(t, np.asarray(series["filtered_velocity"]) * 100, label="filtered")
    axes[0].set(ylabel="forward velocity (cm/s)", title=f"supervisor ({signals.label})")
    pitch = np.degrees(np.asarray(series["rpy"])[:, 1])
    axes[1].plot(t, pitch, lw=0.5, alpha=0.5, label="pitch")
    axes[1].plot(t, np.degrees(np.asarray(series["filtered_pitch"])), label="filtered")
    axes[1].set(ylabel="pitch (deg)")
    axes[2].step(t, gait, where="post", label="gait")
    axes[2].set(yticks=range(len(GAIT_NAMES)), yticklabels=GAIT_NAMES, ylabel="gait", xlabel="t (s)")
    twin = axes[2].twinx()
    twin.plot(t, np.asarray(series["steer"]), color="tab:orange", lw=0.8, label="steer")
    twin.set(ylabel="steer")
    for axis in axes[:2]:
        for change in changes:
            axis.axvline(change, color="gray", ls="--", lw=0.8)
        axis.legend(fontsize=8)
    mode = np.asarray(series["mode"]).astype(int)
    for change in changes:
        k = int(np.searchsorted(t, change))
        axes[2].annotate(MODE_NAMES[mode[min(k, len(mode) - 1)]], (change, gait[min(k, len(gait) - 1)]),
                         fontsize=7, xytext=(3, 3), textcoords="offset points")
    suffix = "" if signals.instance == "supervisor" else f"_{signals.instance}"
    return save(figure, out / f"supervisor{suffix}.png")


def plots(runs: list[InstanceSignals], out: Path) -> list[Path]:
    """The first run's supervisor plot."""
    path = plot_supervisor(runs[0], out)
    return [path] if path else []
