"""`hexapod sweep`: fixed-action runs over a grid of two CPG inputs (Fig. 14's velocity and energy surfaces).

Each grid point runs the scenario with the two inputs held at the point's values from the start
(the CPG starts on its pattern at those values), for `stop_s` of simulated time, in parallel worker
processes. Default grid: the scenario's declared `[learning] actions` ranges (the paper's mu and
phi_hk), 6 x 12 points.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from components.errors import HexapodError, ScenarioError
from cosim.scenario import Scenario
from cosim.system import System, resolve
from learning.config import check_action_inputs, parse_learning
from learning.output_dir import exclusive
from learning.sweep_pool import run_points

#: Points of one sweep grid (each is a whole run of the scenario).
MAX_SWEEP_POINTS = 10_000


@dataclass(frozen=True)
class Axis:
    """One swept input: `input` ("instance.variable") at `values`."""

    input: str
    values: tuple[float, ...]
    unit_scale: float = 1.0      #: shown values = values * unit_scale (e.g. rad -> deg)
    unit: str = ""


def parse_range(text: str, what: str) -> tuple[float, float, int]:
    """'A:B:N' -> (A, B, N)."""
    try:
        low, high, count = text.split(":")
        low_f, high_f, n = float(low), float(high), int(count)
    except ValueError:
        raise HexapodError(f"{what} '{text}': expected A:B:N (low, high, number of points)") from None
    if not (math.isfinite(low_f) and math.isfinite(high_f)) or n < 1 or n > 1000 or (n > 1 and high_f <= low_f):
        raise HexapodError(f"{what} '{text}': needs finite A < B and 1 <= N <= 1000")
    return low_f, high_f, n


def grid_axes(system: System, mu: str | None = None, phase_deg: str | None = None) -> tuple[Axis, Axis]:
    """The two axes of the two declared actions: their ranges, 6 x 12 points by default. A whole-circle second
    action (the phase) is in degrees (`--phase`) and periodic: its high end is left out, as it equals the low
    one. Any other second action takes `--phase` in its own unit."""
    config = parse_learning(system.scenario)
    check_action_inputs(config, system)
    actions = config.actions
    if len(actions) != 2:
        raise ScenarioError(str(system.scenario.path), "learning.actions", f"a sweep covers two actions, this "
                            f"scenario declares {len(actions)} ({', '.join(a.input for a in actions)})")
    first, second = actions
    low, high, n = parse_range(mu, "--mu") if mu else (first.low, first.high, 6)
    a = Axis(first.input, tuple(np.linspace(low, high, n)) if n > 1 else (low,))
    # a whole-circle action (a phase) is given in degrees and its high end left out (it equals the low one)
    degrees = second.circular
    if phase_deg:
        low, high, n = parse_range(phase_deg, "--phase")
        grid = np.linspace(low, high, n) if n > 1 else np.array([low])
        values = tuple(math.radians(v) for v in grid) if degrees else tuple(float(v) for v in grid)
    else:
        values = tuple(np.linspace(second.low, second.high, 12, endpoint=not degrees))
    b = Axis(second.input, values, 180 / math.pi if degrees else 1.0, "deg" if degrees else "")
    if len(a.values) * len(b.values) > MAX_SWEEP_POINTS:
        raise HexapodError(f"a grid of {len(a.values)} x {len(b.values)} = {len(a.values) * len(b.values)} points; "
                           f"at most {MAX_SWEEP_POINTS} (each point is a whole run: seconds of wall time each, "
                           "hours at the bound); sweep a coarser grid or several ranges")
    return a, b


def sweep(scenario: Scenario, axes: tuple[Axis, Axis], stop_s: float, workers: int,
          progress: Callable[[int, int], None] | None = None, backend: str = "local", address: str | None = None,
          store: Path | None = None) -> dict:
    """Every grid point, in `workers` local processes or as Ray tasks (`backend` "ray", `address` a cluster);
    the report (points in grid order, the best point). With `store`, each result is appended to that JSON-lines
    file as it arrives, and a rerun of the same sweep (same scenario text, FMUs, grid and stop time) skips the
    points already there."""
    points = [{axes[0].input: float(a), axes[1].input: float(b)} for a in axes[0].values for b in axes[1].values]
    results: list[dict | None] = [None] * len(points)
    system = resolve(scenario)                       # builds the FMUs if needed, so their hashes are current
    header = {"scenario_sha256": hashlib.sha256(scenario.text.encode()).hexdigest(), "stop_s": stop_s,
              "fmus_sha256": {c.name: hashlib.sha256(c.fmu_path.read_bytes()).hexdigest() for c in system.components},
              "points": points}
    # one sweep per store: two writing the same file would corrupt each other's points
    with exclusive(store.parent, "sweep") if store else contextlib.nullcontext():
        writer = _Store(store, header, results) if store else None
        todo = [i for i, result in enumerate(results) if result is None]
        count = len(points) - len(todo)
        if progress:
            progress(count, len(points))

        def arrived(i: int, result: dict) -> None:
            nonlocal count
            results[i] = result
            count += 1
            if writer:
                writer.add(i, result)
            if progress:
                progress(count, len(points))

        if backend == "ray":
            from learning.ray_backend import sweep_points

            sweep_points(system, [points[i] for i in todo], stop_s, address,
                         on_result=lambda j, result: arrived(todo[j], result))
        else:
            run_points(scenario, [(i, points[i]) for i in todo], stop_s, workers, arrived)
        result = report(results, axes, stop_s)  # type: ignore[arg-type]
        if writer and writer.note:
            result["notes"] = [writer.note]
        return result


def _free_name(path: Path, stem: str) -> Path:
    """path's folder / stem[-n] + path's suffix, the first that does not exist."""
    for attempt in range(10_000):
        candidate = path.with_name(f"{stem}{f'-{attempt}' if attempt else ''}{path.suffix}")
        if not candidate.exists():
            return candidate
    raise HexapodError(f"{path.parent}: no free name for the replaced sweep points")


def _sound(result: object, point: dict) -> bool:
    """Whether a stored result is one this sweep could have written for `point`: its action, finite numbers, a
    boolean fall (a damaged or edited line is computed again rather than trusted)."""
    if not isinstance(result, dict) or result.get("action") != point or not isinstance(result.get("fell"), bool):
        return False
    velocities = [result.get(k) for k in ("forward_velocity_cm_per_s", "settled_velocity_cm_per_s")]
    others = [v for k, v in result.items() if k not in ("action", "fell")]
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in velocities) and \
        all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in others)   # a cost of transport may be inf


def _json_line(line: str) -> object:
    try:
        return json.loads(line)
    except (ValueError, RecursionError):
        return None


class _Store:
    """A sweep's results as they arrive: a JSON header line, then one {"index", "result"} line per point."""

    def __init__(self, path: Path, header: dict, results: list[dict | None]) -> None:
        self.path = path
        self.note: str | None = None
        lines = path.read_text(errors="replace").splitlines() if path.exists() else []
        if lines and _json_line(lines[0]) == header:
            if not path.read_bytes().endswith(b"\n"):   # a line cut off: the next point starts a line of its own
                with path.open("a") as file:
                    file.write("\n")
            for line in lines[1:]:
                try:
                    entry = json.loads(line)
                    index, result = entry["index"], entry["result"]
                except (ValueError, KeyError, TypeError, RecursionError):   # a line cut off by the interruption
                    continue
                if isinstance(index, int) and 0 <= index < len(results) and _sound(result, header["points"][index]):
                    results[index] = result                # anything else is computed again
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            if lines:             # another sweep's points (or a damaged header): kept, never overwritten
                kept = _free_name(path, f"{path.stem}-replaced-{time.strftime('%Y%m%dT%H%M%S')}")
                path.rename(kept)
                self.note = (f"{path} held another sweep's {len(lines) - 1} point(s) (its scenario, FMUs, grid or "
                             f"stop time differ); moved to {kept.name}, this sweep starts over")
            path.write_text(json.dumps(header) + "\n")

    def add(self, index: int, result: dict) -> None:
        try:
            with self.path.open("a") as file:
                file.write(json.dumps({"index": index, "result": result}) + "\n")
        except OSError as error:            # a full disk: the points so far stay, a rerun goes on from them
            raise HexapodError(f"{self.path}: the sweep's points cannot be written ({error.strerror}); a rerun "
                               "goes on from the points already there") from None


def report(points: list[dict], axes: tuple[Axis, Axis], stop_s: float) -> dict:
    standing = [p for p in points if not p["fell"]]
    best = max(standing or points, key=lambda p: p["forward_velocity_cm_per_s"])
    return {"axes": [dataclasses.asdict(a) for a in axes], "stop_s": stop_s, "points": points, "best": best}


def plot_sweep(result: dict, out: Path, marks: dict[str, dict[str, float]] | None = None) -> list[Path]:
    """Velocity and energy over the grid (like Fig. 14), with optional marked actions (label -> values)."""
    from components.plotting import plt, save

    axes = [Axis(a["input"], tuple(a["values"]), a["unit_scale"], a["unit"]) for a in result["axes"]]
    x = np.array(axes[1].values) * axes[1].unit_scale
    y = np.array(axes[0].values)
    shape = (len(y), len(x))
    paths = []
    for key, label, name in (("forward_velocity_cm_per_s", "forward velocity (cm/s)", "sweep_velocity.png"),
                             ("mechanical_energy_j", "int |tau . qdot| dt (J)", "sweep_energy.png")):
        grid = np.array([p[key] for p in result["points"]]).reshape(shape)
        figure, axis = plt.subplots(figsize=(8, 5))
        mesh = axis.pcolormesh(x, y, grid, shading="nearest", cmap="viridis")
        figure.colorbar(mesh, ax=axis, label=label)
        if len(x) > 1 and len(y) > 1:
            axis.contour(x, y, grid, colors="white", linewidths=0.6, alpha=0.7)
        best = result["best"]["action"]
        axis.plot(best[axes[1].input] * axes[1].unit_scale, best[axes[0].input], "r*", ms=14, label="best point")
        for mark_label, values in (marks or {}).items():
            axis.plot(values[axes[1].input] * axes[1].unit_scale, values[axes[0].input], "wo", mec="k", ms=9,
                      label=mark_label)
        axis.set(xlabel=f"{axes[1].input} ({axes[1].unit or 'value'})", ylabel=axes[0].input,
                 title=f"{label}, {result['stop_s']:g} s runs")
        axis.legend(fontsize=8, loc="lower right")
        paths.append(save(figure, out / name))
    return paths
