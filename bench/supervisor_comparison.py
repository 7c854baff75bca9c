"""The gait-transition issue's evidence: the hill course walked with one gait only (with and without heading
hold) and with the supervisor choosing the gait; and straight-line speed with and without heading hold for
every gait and terrain. The stroke-and-gaits issue's: the supervisor's expected-velocity table (every gait and
mapping on every incline of its grid) and the steep hill course walked by every gait and the supervisor with
both mappings.

    python -m bench.supervisor_comparison [--json PATH]      # the hill course and the straight lines
    python -m bench.supervisor_comparison --expected    # the table: bench/results/supervisor_expected_velocity.json
    python -m bench.supervisor_comparison --steep       # the steep course: bench/results/steep_hill_course.json
    python -m bench.supervisor_comparison --line        # the line follower: bench/results/line_follower.json
    python -m bench.supervisor_comparison --steep-substep   # bench/results/steep_hill_course_substep.json

Time to finish: when the body first reaches the course's finish line (the end of the ramp down plus 0.5 m),
within the stop time.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from components.cpg.gaits import GAITS
from components.robot.terrain import PRESETS
from cosim.run import run_scenario
from cosim.scenario import Scenario, load_scenario, scenario_variant
from cosim.system import resolve

ROOT = Path(__file__).resolve().parents[1]
FINISH_X_M = 4.5
STOP_S = 150.0
SUPERVISED = ROOT / "scenarios" / "hill_course_supervised.toml"
STEEP = ROOT / "scenarios" / "steep_hill_course.toml"
STEEP_SUPERVISED = ROOT / "scenarios" / "steep_hill_course_supervised.toml"
STEEP_FINISH_X_M = 4.6
#: Over the crest: from 0.1 m before the plateau's end (x = 3.0 m) to 0.2 m down the descent (along x).
CREST_WINDOW_M = (2.9, 3.2)
STEEP_STOP_S = 300.0
RESULTS = ROOT / "bench" / "results"
EXPECTED_RESULT = RESULTS / "supervisor_expected_velocity.json"
STEEP_RESULT = RESULTS / "steep_hill_course.json"
HILL_RESULT = RESULTS / "supervisor_comparison.json"
MAPPINGS = ("joint", "cartesian")
#: The expected-velocity runs: FLAT_M of level ground, LEAD_M at half the incline (an entry a gait can take),
#: then the incline for ever; the velocity is taken over MEASURE_S from when the body is ON_M into the incline.
FLAT_M, LEAD_M, ON_M, MEASURE_S, TABLE_STOP_S = 0.6, 0.3, 0.25, 60.0, 150.0


def _with_supervisor(parameters: dict[str, object]) -> Scenario:
    changes = {f"components.supervisor.parameters.{k}": v for k, v in parameters.items()}
    return scenario_variant(load_scenario(SUPERVISED), {**changes, "experiment.stop": STOP_S})


def _open_loop(gait: int) -> Scenario:
    return scenario_variant(load_scenario(ROOT / "scenarios" / "hill_course.toml"),
                            {"components.cpg.inputs.gait": gait, "experiment.stop": STOP_S})


def course_runs() -> dict[str, Scenario]:
    """Label -> scenario."""
    runs: dict[str, Scenario] = {}
    for gait in GAITS:
        runs[f"{gait.name} only, open loop"] = _open_loop(gait.index)
        runs[f"{gait.name} only, heading held"] = _with_supervisor(_fixed_gait(gait.index))
    runs["supervisor (tripod / wave on ramps / wave after a stall), heading held"] = _with_supervisor({})
    runs["supervisor with the paper's quadruped on ramps, heading held"] = _with_supervisor({"climb_gait": 1})
    runs["supervisor, performance criterion (the joint mapping's table), heading held"] = _with_supervisor(
        {"criterion": 1})
    return runs


def walk(scenario: Scenario, label: str, finish_x_m: float = FINISH_X_M, stop_s: float = STOP_S,
         window_m: tuple[float, float] | None = None) -> dict:
    """Walk to the finish line: its time (None if not reached: JSON has no NaN), the metrics, the gait changes;
    with `window_m`, the time from the body's first reaching its start to its first reaching its end (None if
    not) and the supervisor's filtered velocity's minimum in between."""
    system = resolve(scenario)
    finish: dict[str, float] = {}
    reached: dict[float, float] = {}
    slowest: dict[str, float] = {}                  # the filtered velocity's minimum inside the window
    changes: list[float] = []
    gaits: list[str] = []
    supervised = bool(system.of_kind("supervisor"))
    last = {"gait": None}

    def watch(master: object) -> bool:
        x = float(master.get("robot", "base_position")[0])
        for edge in window_m or ():
            if edge not in reached and x >= edge:
                reached[edge] = master.time_s
        if supervised and window_m and len(reached) == 1:
            slowest["v"] = min(slowest.get("v", math.inf), float(master.get("supervisor", "filtered_velocity")))
        if "t" not in finish and x >= finish_x_m:
            finish["t"] = master.time_s
        if supervised:
            gait = int(master.get("supervisor", "gait"))
            if last["gait"] is not None and gait != last["gait"]:
                changes.append(master.time_s)
                gaits.append(GAITS[gait].name)
            last["gait"] = gait
        return "t" in finish                     # stop at the finish line

    result = run_scenario(system, stop_s, log=False, controller=watch)
    m = result.main_metrics
    window = {"window_s": reached[window_m[1]] - reached[window_m[0]] if len(reached) == 2 else None,
              "window_min_filtered_velocity_m_per_s": slowest.get("v")} if window_m else {}
    return {"label": label, "finish_s": finish.get("t"), "distance_m": m.distance_m, **window,
            "changes_s": changes, "gaits_after": gaits,
            "energy_j": m.mechanical_energy_j, "cost_of_transport": m.cost_of_transport, "fell": m.fell,
            "lateral_drift_cm": m.lateral_drift_m * 100, "gait_changes": len(changes),
            "regions": m.regions}


#: Heading hold on a straight line: the supervisor's links, as in hill_course_supervised.toml.
HOLD_LINKS = [{"from": "robot.base_linear_velocity[0]", "to": "supervisor.velocity"},
              {"from": "robot.base_rpy", "to": "supervisor.rpy"},
              {"from": "supervisor.gait", "to": "cpg.gait"},
              {"from": "supervisor.steer", "to": "cpg.steer"}]


def straight(gait: int, terrain: str, held: bool) -> Scenario:
    """20 s of one gait on one terrain preset (the gait-terrain reference runs), heading held or open loop."""
    from bench.reference_results import gait_terrain_scenario

    open_loop = gait_terrain_scenario(gait, terrain, 20.0)
    if not held:
        return open_loop
    fixed = _fixed_gait(gait)
    links = [{"from": str(c.source), "to": str(c.target)} for c in open_loop.connections] + HOLD_LINKS
    return scenario_variant(open_loop, {"components.supervisor": {"fmu": "supervisor", "parameters": fixed},
                                        "connections": links}, name=f"{open_loop.name}_held")


def straight_line() -> dict[str, dict[str, dict[str, float]]]:
    """terrain -> gait -> {open, held}: forward velocity (cm/s) and lateral drift (cm) over 20 s."""
    table: dict[str, dict[str, dict[str, float]]] = {}
    for terrain in PRESETS:
        for gait in GAITS:
            row = {}
            for mode in ("open", "held"):
                m = run_scenario(resolve(straight(gait.index, terrain, mode == "held")), 20.0, log=False).main_metrics
                row[mode] = {"v": m.forward_velocity_cm_per_s, "drift": m.lateral_drift_m * 100, "fell": m.fell}
            table.setdefault(terrain, {})[gait.name] = row
    return table


def markdown(course: list[dict], straight: dict) -> str:
    lines = ["| hill course | time to x = 4.5 m | distance | energy | cost of transport | gait changes | falls |",
             "|---|---|---|---|---|---|---|"]
    for r in course:
        finish = f"{r['finish_s']:.1f} s" if r["finish_s"] is not None else f"not in {STOP_S:g} s"
        lines.append(f"| {r['label']} | {finish} | {r['distance_m']:.2f} m | {r['energy_j']:.1f} J | "
                     f"{r['cost_of_transport']:.2f} | {r['gait_changes']} | {'yes' if r['fell'] else 'none'} |")
    lines += ["", "| terrain | " + " | ".join(f"{g.name} open / held" for g in GAITS) + " |",
              "|---|" + "---|" * len(GAITS)]
    for terrain, row in straight.items():
        cells = [f"{row[g.name]['open']['v']:.2f} ({row[g.name]['open']['drift']:+.0f}) / "
                 f"{row[g.name]['held']['v']:.2f} ({row[g.name]['held']['drift']:+.0f})" for g in GAITS]
        lines.append(f"| {terrain} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _fixed_gait(gait: int) -> dict[str, object]:
    """The supervisor's parameters for one gait throughout (the incline criterion with every mode on it)."""
    return {"criterion": 0, "easy_gait": gait, "climb_gait": gait, "slow_gait": gait}


def steep_variant(mapping: str, supervisor: dict[str, object], course: list[dict] | None = None,
                  stop_s: float = STEEP_STOP_S) -> Scenario:
    """The steep course's scenario with `mapping`, the supervisor's parameters replaced by `supervisor`, and
    another `course` if given."""
    edits: dict[str, object] = {"components.legs.parameters.mapping": MAPPINGS.index(mapping),
                                "components.supervisor.parameters": supervisor, "experiment.stop": stop_s,
                                "logging.enabled": False}
    if course is not None:
        edits["components.robot.course"] = course
    return scenario_variant(load_scenario(STEEP), edits)


def incline_course(incline_deg: float) -> list[dict]:
    return [{"length": FLAT_M, "terrain": "sand_paper", "slope_deg": 0.0},
            {"length": LEAD_M, "terrain": "sand_paper", "slope_deg": incline_deg / 2},
            {"terrain": "sand_paper", "slope_deg": incline_deg}]


def incline_velocity(mapping: str, gait: int, incline_deg: float) -> dict[str, object]:
    """One gait's forward velocity (world x, m/s) on an incline entered from the level: over MEASURE_S from when
    the body is ON_M into it; 0 (and `got_on` false) if it never gets that far in TABLE_STOP_S."""
    system = resolve(steep_variant(mapping, _fixed_gait(gait), incline_course(incline_deg), TABLE_STOP_S))
    start_x = FLAT_M + LEAD_M + ON_M
    seen: dict[str, float] = {}

    def watch(master: object) -> bool:
        x = float(master.get("robot", "base_position")[0])
        if "t0" not in seen and x >= start_x:
            seen["t0"], seen["x0"] = master.time_s, x
        if "t0" in seen and master.time_s >= seen["t0"] + MEASURE_S:
            seen["x1"] = x
            return True
        return False

    metrics = run_scenario(system, TABLE_STOP_S, log=False, controller=watch).main_metrics
    got_on = "x1" in seen
    velocity = (seen["x1"] - seen["x0"]) / MEASURE_S if got_on else 0.0
    return {"velocity_m_per_s": max(velocity, 0.0), "got_on": got_on, "fell": metrics.fell,
            "lateral_drift_cm": metrics.lateral_drift_m * 100}


def expected_velocity_table() -> dict[str, object]:
    """Mapping -> the 15 expected velocities (gait-major, at the supervisor's incline grid) and each run's detail."""
    from components.supervisor.criterion import INCLINE_GRID_DEG

    tables: dict[str, object] = {}
    for mapping in MAPPINGS:
        rows = [[incline_velocity(mapping, gait.index, incline) for incline in INCLINE_GRID_DEG] for gait in GAITS]
        tables[mapping] = {"expected_velocity_m_per_s": [round(r["velocity_m_per_s"], 4) for row in rows for r in row],
                           "runs": {gait.name: row for gait, row in zip(GAITS, rows, strict=True)}}
        print(mapping, tables[mapping]["expected_velocity_m_per_s"], flush=True)
    return {"source": "python -m bench.supervisor_comparison --expected (steep_hill_course.toml: CPG defaults, "
                      "heading held, one gait throughout; "
                      f"{FLAT_M} m level, {LEAD_M} m at half the incline, then the incline; world-x velocity over "
                      f"{MEASURE_S:g} s from {ON_M} m into it)",
            "incline_grid_deg": list(INCLINE_GRID_DEG), "gaits": [g.name for g in GAITS], "mappings": tables}


LINE_RESULT = RESULTS / "line_follower.json"
LINE_TERRAINS = ("flat", "sand_paper", "up_slope_10deg")
LINE_STOP_S = 60.0
#: The look-ahead and crab-rate gains tried on the quadruped before the defaults were chosen (m, rad/s).
LINE_GAINS = ((0.3, 0.05), (0.3, 0.2), (0.6, 0.05), (0.6, 0.1), (0.6, 0.2), (1.0, 0.1))


def line_walk(gait: int, terrain: str, line: dict[str, object] | None) -> dict[str, float]:
    """LINE_STOP_S s of one gait, heading held, with the line follower's `line` parameters (None: off): the
    forward velocity, the final lateral offset and heading, and the largest |y| over the second half (cm, deg)."""
    held = straight(gait, terrain, True)
    links = [{"from": str(c.source), "to": str(c.target)} for c in held.connections]
    links.append({"from": "robot.base_position", "to": "supervisor.position"})
    scenario = scenario_variant(held, {"components.supervisor.parameters": {**_fixed_gait(gait), **(line or {})},
                                       "connections": links, "experiment.stop": LINE_STOP_S})
    samples: list[tuple[float, float, float]] = []

    def watch(master: object) -> bool:
        if round(master.time_s * 100) % 100 == 0:
            position = master.get("robot", "base_position")
            samples.append((master.time_s, float(position[1]), math.degrees(float(master.get("robot", "base_rpy")[2]))))
        return False

    metrics = run_scenario(resolve(scenario), LINE_STOP_S, log=False, controller=watch).main_metrics
    late = [abs(y) for t, y, _ in samples if t >= LINE_STOP_S / 2]
    return {"v_cm_per_s": metrics.forward_velocity_cm_per_s, "final_y_cm": samples[-1][1] * 100,
            "final_yaw_deg": samples[-1][2], "max_late_y_cm": max(late) * 100, "fell": metrics.fell}


def line_follower() -> dict[str, object]:
    """The line follower against heading hold alone for every gait and LINE_TERRAINS, and the gains tried on the
    quadruped on flat ground and up the slope."""
    from components.supervisor.criterion import SupervisorParameters

    d = SupervisorParameters()
    on = {"line_follow": True}
    table = {terrain: {gait.name: {"held": line_walk(gait.index, terrain, None),
                                   "line": line_walk(gait.index, terrain, on)} for gait in GAITS}
             for terrain in LINE_TERRAINS}
    gains = {f"{lookahead} m, {gain} rad/s": {terrain: line_walk(1, terrain, {
        "line_follow": True, "line_lookahead": lookahead, "line_integral_gain": gain})
        for terrain in ("flat", "up_slope_10deg")} for lookahead, gain in LINE_GAINS}
    return {"source": "python -m bench.supervisor_comparison --line (the straight-line runs, 60 s, joint mapping)",
            "defaults": {"line_lookahead_m": d.line_lookahead_m, "line_integral_gain": d.line_integral_gain_per_s},
            "table": table, "quadruped_gains": gains}


def line_markdown(result: dict) -> str:
    lines = ["| terrain | gait | heading held: v, y at 60 s, max \\|y\\| 30-60 s | line follower: v, y at 60 s, "
             "max \\|y\\| 30-60 s, heading at 60 s |", "|---|---|---|---|"]
    for terrain, row in result["table"].items():
        for gait, cell in row.items():
            h, f = cell["held"], cell["line"]
            lines.append(f"| {terrain} | {gait} | {h['v_cm_per_s']:.2f} cm/s, {h['final_y_cm']:+.1f} cm, "
                         f"{h['max_late_y_cm']:.1f} cm | {f['v_cm_per_s']:.2f} cm/s, {f['final_y_cm']:+.1f} cm, "
                         f"{f['max_late_y_cm']:.1f} cm, {f['final_yaw_deg']:+.0f} deg |")
    lines += ["", "| quadruped: look-ahead, crab rate | flat: max \\|y\\| 30-60 s | up 10 deg: max \\|y\\| 30-60 s |",
              "|---|---|---|"]
    for name, cells in result["quadruped_gains"].items():
        lines.append(f"| {name} | {cells['flat']['max_late_y_cm']:.1f} cm | "
                     f"{cells['up_slope_10deg']['max_late_y_cm']:.1f} cm |")
    return "\n".join(lines)


STEEP_SUBSTEP_RESULT = RESULTS / "steep_hill_course_substep.json"
#: The robot's sub-steps of the steep course's sub-step study (s): the rigid law's converged 1 ms (on the level and
#: 10 deg), a half, a quarter and an eighth of it.
STEEP_SUB_STEPS_S = (1e-3, 0.5e-3, 0.25e-3, 0.125e-3)


def steep_substep() -> dict[str, object]:
    """The steep course's _compared_runs at each of STEEP_SUB_STEPS_S, both mappings."""
    results: dict[str, dict[str, list[dict]]] = {}
    for mapping in MAPPINGS:
        runs = _compared_runs(mapping)
        for sub_step in STEEP_SUB_STEPS_S:
            walked = []
            for label, supervisor in runs.items():
                scenario = scenario_variant(steep_variant(mapping, supervisor),
                                            {"components.robot.parameters.sub_step": sub_step})
                r = walk(scenario, label, STEEP_FINISH_X_M, STEEP_STOP_S, CREST_WINDOW_M)
                walked.append({"label": label, "sub_step_s": sub_step, "finish_s": r["finish_s"],
                               "distance_m": r["distance_m"], "fell": r["fell"], "window_s": r["window_s"],
                               "gait_changes": r["gait_changes"], "regions": r["regions"]})
                print(mapping, sub_step, label, r["finish_s"], r["fell"], flush=True)
            results.setdefault(mapping, {})[f"{sub_step * 1e3:g} ms"] = walked
    return {"source": "python -m bench.supervisor_comparison --steep-substep", "finish_x_m": STEEP_FINISH_X_M,
            "stop_s": STEEP_STOP_S, "mappings": results}


def _column_labels(nested: dict[str, dict[str, list[dict]]]) -> list[str]:
    """The short labels of the runs of the first entry of a two-level result (the tables' columns)."""
    first = next(iter(next(iter(nested.values())).values()))
    return [r["label"].split(",")[0] for r in first]


def substep_markdown(result: dict) -> str:
    labels = _column_labels(result["mappings"])
    lines = ["| mapping | sub-step | " + " | ".join(labels) + " | the tripod's time on the 28 deg ramp |",
             "|---|---|" + "---|" * (len(labels) + 1)]
    for mapping, steps in result["mappings"].items():
        for sub_step, runs in steps.items():
            cells = [f"{r['finish_s']:.1f} s" if r["finish_s"] is not None else
                     ("fell" if r["fell"] else f"not in {result['stop_s']:g} s") + f" (x = {r['distance_m']:.2f} m)"
                     for r in runs]
            ramp = "-" if runs[0]["fell"] else f"{runs[0]['regions'][2]['time_s']:.1f} s"
            lines.append(f"| {mapping} | {sub_step} | " + " | ".join(cells) + f" | {ramp} |")
    return "\n".join(lines)


def _performance(mapping: str, **changes: float) -> dict[str, object]:
    """The supervisor's parameters for the performance criterion with `mapping`'s table (and `changes`)."""
    return {"criterion": 1, "expected_velocity": mapping_table(mapping), **changes}


def _compared_runs(mapping: str) -> dict[str, dict[str, object]]:
    """The sub-step study's and the variants' runs: the tripod alone (first), the wave and the mirror quadruped
    alone (the gaits that get up the 28 deg ramp with one mapping or the other), the supervisor (last)."""
    return {"tripod only": _fixed_gait(0), "wave only": _fixed_gait(2), "mirror_quadruped only": _fixed_gait(3),
            "supervisor, performance criterion": _performance(mapping)}


def mapping_table(mapping: str) -> list[float]:
    """The committed expected-velocity table of `mapping` (bench/results/supervisor_expected_velocity.json)."""
    return json.loads(EXPECTED_RESULT.read_text())["mappings"][mapping]["expected_velocity_m_per_s"]


def steep_runs(mapping: str) -> dict[str, Scenario]:
    """Label -> scenario on the steep course with `mapping`: each gait alone (heading held), the supervisor's
    performance criterion with the mapping's table, and its incline criterion (the wave on ramps)."""
    runs = {f"{gait.name} only": steep_variant(mapping, _fixed_gait(gait.index)) for gait in GAITS}
    runs["supervisor, performance criterion"] = steep_variant(mapping, _performance(mapping))
    runs["supervisor, incline criterion (wave on ramps)"] = steep_variant(mapping, {"criterion": 0})
    for name, values in SENSITIVITY.items():                 # the performance criterion's stall timing
        for value in values:
            unit = "m" if name == "retry_distance" else "s"
            runs[f"supervisor, performance criterion, {name} {value:g} {unit}"] = steep_variant(
                mapping, _performance(mapping, **{name: value}))
    return runs


#: The stall rule's timing around its defaults (2 s, 20 s, 0.24 m), on the steep course; a retry distance of
#: 1000 m leaves only the time.
SENSITIVITY = {"slow_dwell": (1.0, 4.0, 8.0), "slow_retry": (10.0, 40.0), "retry_distance": (0.12, 0.48, 1000.0)}


def steep_course() -> dict[str, object]:
    """Mapping -> every run of steep_runs walked to the finish line (or STEEP_STOP_S)."""
    results = {}
    for mapping in MAPPINGS:
        results[mapping] = [walk(scenario, label, STEEP_FINISH_X_M, STEEP_STOP_S, CREST_WINDOW_M)
                            for label, scenario in steep_runs(mapping).items()]
        for r in results[mapping]:
            print(mapping, r["label"], r["finish_s"], round(r["distance_m"], 2), r["gait_changes"], flush=True)
    return {"source": "python -m bench.supervisor_comparison --steep (scenarios/steep_hill_course.toml)",
            "finish_x_m": STEEP_FINISH_X_M, "stop_s": STEEP_STOP_S, "crest_window_m": list(CREST_WINDOW_M),
            "mappings": results, "variants": course_variants()}


#: Changes of the steep course (against tuning it to one outcome): the descent's angle, the plateau's length and
#: a graded descent (half its angle for 0.2 m first).
VARIANTS: dict[str, dict[str, float | bool]] = {
    "descent 16 deg": {"descent_deg": -16.0}, "descent 24 deg": {"descent_deg": -24.0},
    "plateau 0.5 m": {"plateau_m": 0.5}, "plateau 1.1 m": {"plateau_m": 1.1}, "graded descent": {"graded": True}}


def steep_course_regions(descent_deg: float | None = None, plateau_m: float | None = None,
                         graded: bool = False) -> tuple[list[dict], float]:
    """The steep course's regions with one change, and its finish line (1 m past the descent's foot)."""
    import tomllib

    regions = tomllib.loads(STEEP.read_text())["components"]["robot"]["course"]
    if descent_deg is not None:
        regions[5]["slope_deg"] = descent_deg
    if plateau_m is not None:
        regions[4]["length"] = plateau_m
    if graded:
        regions[5:6] = [{**regions[5], "length": 0.2, "slope_deg": regions[5]["slope_deg"] / 2},
                        {**regions[5], "length": regions[5]["length"] - 0.2}]
    return regions, sum(r["length"] for r in regions if "length" in r) + 1.0


def course_variants() -> dict[str, dict[str, list[dict]]]:
    """Variant -> mapping -> the _compared_runs (the supervisor: performance, the mapping's table)."""
    results: dict[str, dict[str, list[dict]]] = {}
    for name, change in VARIANTS.items():
        regions, finish = steep_course_regions(**change)
        for mapping in MAPPINGS:
            walked = [walk(steep_variant(mapping, supervisor, regions), label, finish, STEEP_STOP_S)
                      for label, supervisor in _compared_runs(mapping).items()]
            for r in walked:
                r["finish_x_m"] = finish
            results.setdefault(name, {})[mapping] = walked
            print(name, mapping, [(r["label"], r["finish_s"]) for r in walked], flush=True)
    return results


README = ROOT / "components" / "supervisor" / "README.md"
TOP_README = ROOT / "README.md"
KIND = "supervisor"


def expected_markdown(result: dict) -> str:
    """The expected-velocity table (cm/s) of the committed file, one row per mapping and gait."""
    grid = result["incline_grid_deg"]
    lines = ["| mapping | gait | " + " | ".join(f"{g:+g} deg" for g in grid) + " |",
             "|---|---|" + "---|" * len(grid)]
    for mapping, table in result["mappings"].items():
        values = table["expected_velocity_m_per_s"]
        for k, gait in enumerate(result["gaits"]):
            row = values[k * len(grid):(k + 1) * len(grid)]
            lines.append(f"| {mapping} | {gait} | " + " | ".join(f"{v * 100:.2f}" if v > 0 else "0 (never on)"
                                                              for v in row) + " |")
    return "\n".join(lines)


def steep_markdown(result: dict) -> str:
    """The steep course's table of the committed file: time to the finish line or distance, per mapping."""
    lines = [f"| mapping | run | time to x = {result['finish_x_m']:g} m | distance | over the crest "
             f"(x {result['crest_window_m'][0]:g} -> {result['crest_window_m'][1]:g} m) | energy | gait changes (s) "
             "| falls |", "|---|---|---|---|---|---|---|---|"]
    for mapping, runs in result["mappings"].items():
        for r in runs:
            finish = f"{r['finish_s']:.1f} s" if r["finish_s"] is not None else f"not in {result['stop_s']:g} s"
            changes = ", ".join(f"{t:.0f}" for t in r["changes_s"]) or "none"
            crest = f"{r['window_s']:.1f} s" if r["window_s"] is not None else "-"
            lines.append(f"| {mapping} | {r['label']} | {finish} | {r['distance_m']:.2f} m | {crest} | "
                         f"{r['energy_j']:.1f} J | "
                         f"{changes} | {'yes' if r['fell'] else 'none'} |")
    return "\n".join(lines)


def _run(runs: list[dict], label: str) -> dict:
    return next(r for r in runs if r["label"] == label)


def _against(time_s: float, other_s: float) -> str:
    """"N s before" / "N s after" / "level with" (within 0.1 s)."""
    if abs(time_s - other_s) < 0.1:
        return "level with"
    return f"{abs(other_s - time_s):.1f} s {'before' if time_s < other_s else 'after'}"


def overview_markdown(steep: dict, hill: dict, substep: dict) -> str:
    """The top README's sentences on the supervisor, from the committed files (the comparisons computed here)."""
    perf = "supervisor, performance criterion"
    sentences = []
    for mapping in MAPPINGS:
        runs = steep["mappings"][mapping]
        alone = {g.name: _run(runs, f"{g.name} only")["finish_s"] for g in GAITS}
        best = min((t, g) for g, t in alone.items() if t is not None)
        supervised = _run(runs, perf)["finish_s"]
        top = ramp_top_x_m()
        never = [f"the {g}" for g, t in alone.items() if t is None and _run(runs, f"{g} only")["distance_m"] < top]
        hung = [f"the {g}" for g, t in alone.items() if t is None and _run(runs, f"{g} only")["distance_m"] >= top]
        tripod = _run(runs, "tripod only")
        sentences.append(
            f"With the {mapping} mapping the supervised run reaches x = {steep['finish_x_m']:g} m in "
            f"{supervised:.1f} s, {_against(supervised, best[0])} the fastest gait alone (the {best[1]}, "
            f"{best[0]:.1f} s; the tripod alone takes {tripod['window_s']:.0f} s over the crest)"
            + (f"; {' and '.join(never)} alone never get{'s' if len(never) == 1 else ''} up the 28 deg ramp"
               if never else "")
            + (f"; {' and '.join(hung)} alone get{'s' if len(hung) == 1 else ''} up it and never over the crest"
               if hung else "") + ".")
    first = level = quiet = behind = 0
    for mappings in steep["variants"].values():
        for runs in mappings.values():
            alone = [r["finish_s"] for r in runs[:-1] if r["finish_s"] is not None]
            difference = runs[-1]["finish_s"] - min(alone)
            first += difference <= -0.1
            level += abs(difference) < 0.1
            quiet += abs(difference) < 0.1 and runs[-1]["gait_changes"] == 0
            behind += difference >= 0.1
    sentences.append(f"On {len(steep['variants'])} variants of the course (the descent's angle, the plateau's length, "
                     f"a graded descent) with both mappings it is first {first} times, within 0.1 s of the fastest "
                     f"gait alone {level} times ({quiet} of them without a gait change) and behind {behind} times.")
    sentences.append(substep_sentence(substep))
    h_tripod = _run(hill["course"], "tripod only, heading held")["finish_s"]
    h_perf = _run(hill["course"], "supervisor, performance criterion (the joint mapping's table), heading held")
    h_incline = _run(hill["course"], "supervisor (tripod / wave on ramps / wave after a stall), heading held")
    sentences.append(f"On the gentler hill course (mu 0.5, 10 deg ramps) the tripod alone takes {h_tripod:.1f} s, the "
                     f"performance criterion {h_perf['finish_s']:.1f} s with {h_perf['gait_changes']} gait changes, "
                     f"and the pitch-threshold criterion, the wave on the ramps, {h_incline['finish_s']:.1f} s.")
    return " ".join(sentences)


def ramp_top_x_m() -> float:
    """Where the steep course's graded ramp ends (x, m): the level and the three ramp regions."""
    regions, _ = steep_course_regions()
    return sum(r["length"] for r in regions[:4])


def substep_leads(substep: dict) -> dict[str, dict[str, tuple[float, float, str]]]:
    """Mapping -> sub-step -> (the supervisor's time, the fastest gait alone's, its label) on the steep course."""
    leads: dict[str, dict[str, tuple[float, float, str]]] = {}
    for mapping, steps in substep["mappings"].items():
        for sub_step, runs in steps.items():
            best = min((r["finish_s"], r["label"]) for r in runs[:-1] if r["finish_s"] is not None)
            leads.setdefault(mapping, {})[sub_step] = (runs[-1]["finish_s"], best[0], best[1])
    return leads


def substep_sentence(substep: dict) -> str:
    """The top README's sentence on the steep course's sub-step study."""
    leads = substep_leads(substep)
    steps = list(next(iter(leads.values())))
    parts = []
    for mapping, by_step in leads.items():
        ahead = [best - supervised for supervised, best, _ in by_step.values() if supervised is not None]
        times = [supervised for supervised, _, _ in by_step.values() if supervised is not None]
        spread = 100 * (max(times) - min(times)) / min(times)
        parts.append(f"with the {mapping} mapping {min(ahead):.1f} to {max(ahead):.1f} s ahead of the fastest gait "
                     f"alone (its own time {min(times):.1f} to {max(times):.1f} s, a spread of {spread:.0f} %)")
    fell = [k for k, runs in substep["mappings"]["cartesian"].items() if runs[0]["fell"]]
    first = sum(supervised is not None and supervised < best for by_step in leads.values()
                for supervised, best, _ in by_step.values())
    cases = sum(len(by_step) for by_step in leads.values())
    where = "at every one with both mappings" if first == cases else f"in {first} of {cases} (sub-step, mapping) pairs"
    return (f"Across the robot's sub-step ({steps[0]} to {steps[-1]}) the supervised run finishes first {where}: "
            + "; ".join(parts) + "." + (f" At {', '.join(fell)} the Cartesian tripod falls on the 28 deg ramp; the "
                                        "supervisor takes the mirror quadruped up it." if fell else ""))


def variants_markdown(result: dict) -> str:
    """The course variants' table: time to each one's finish line, per mapping."""
    labels = _column_labels(result["variants"])
    lines = ["| course | mapping | finish line | " + " | ".join(labels) + " |", "|---|---|---|" + "---|" * len(labels)]
    for name, mappings in result["variants"].items():
        for mapping, runs in mappings.items():
            cells = [f"{r['finish_s']:.1f} s" if r["finish_s"] is not None else f"not in {result['stop_s']:g} s"
                     for r in runs]
            lines.append(f"| {name} | {mapping} | x = {runs[0]['finish_x_m']:g} m | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def write_tables() -> None:
    """The supervisor README's generated blocks from the committed files."""
    from components import doc_blocks

    text = doc_blocks.replace(README.read_text(), KIND, "expected",
                              expected_markdown(json.loads(EXPECTED_RESULT.read_text())))
    steep = json.loads(STEEP_RESULT.read_text())
    text = doc_blocks.replace(text, KIND, "steep", steep_markdown(steep))
    text = doc_blocks.replace(text, KIND, "substep", substep_markdown(json.loads(STEEP_SUBSTEP_RESULT.read_text())))
    text = doc_blocks.replace(text, KIND, "variants", variants_markdown(steep))
    hill = json.loads(HILL_RESULT.read_text())
    text = doc_blocks.replace(text, KIND, "hill", markdown(hill["course"], hill["straight"]))
    text = doc_blocks.replace(text, KIND, "line", line_markdown(json.loads(LINE_RESULT.read_text())))
    README.write_text(text)
    TOP_README.write_text(doc_blocks.replace(TOP_README.read_text(), KIND, "overview", overview_markdown(
        steep, hill, json.loads(STEEP_SUBSTEP_RESULT.read_text()))))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, default=HILL_RESULT, help=f"default {HILL_RESULT.relative_to(ROOT)}")
    parser.add_argument("--expected", action="store_true", help="measure the supervisor's expected-velocity table")
    parser.add_argument("--steep", action="store_true", help="the steep hill course, both mappings")
    parser.add_argument("--line", action="store_true", help="the line follower against heading hold alone")
    parser.add_argument("--steep-substep", action="store_true", help="the steep course at four robot sub-steps")
    parser.add_argument("--tables", action="store_true", help="rewrite the README's blocks from the committed files")
    args = parser.parse_args()
    if args.line:
        LINE_RESULT.write_text(json.dumps(line_follower(), indent=1) + "\n")
    if args.steep_substep:
        STEEP_SUBSTEP_RESULT.write_text(json.dumps(steep_substep(), indent=1) + "\n")
    if args.expected:
        EXPECTED_RESULT.write_text(json.dumps(expected_velocity_table(), indent=1) + "\n")
    if args.steep:
        STEEP_RESULT.write_text(json.dumps(steep_course(), indent=1, default=float) + "\n")
    if args.expected or args.steep or args.line or args.steep_substep or args.tables:
        write_tables()
        return
    course = [walk(scenario, label) for label, scenario in course_runs().items()]
    straight = straight_line()
    print(markdown(course, straight))
    args.json.write_text(json.dumps({"source": "python -m bench.supervisor_comparison", "course": course,
                                     "straight": straight}, indent=1) + "\n")
    if args.json == HILL_RESULT:
        write_tables()


if __name__ == "__main__":
    main()
