"""The gait-transition issue's evidence: the hill course walked with one gait only (with and without heading
hold) and with the supervisor choosing the gait; and straight-line speed with and without heading hold for
every gait and terrain.

    python -m bench.supervisor_comparison [--json PATH]

Time to finish: when the body first reaches FINISH_X_M (the end of the ramp down plus 0.5 m), within STOP_S.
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
        fixed = {"easy_gait": gait.index, "climb_gait": gait.index, "slow_gait": gait.index}
        runs[f"{gait.name} only, heading held"] = _with_supervisor(fixed)
    runs["supervisor (tripod / wave on ramps / wave after a stall), heading held"] = _with_supervisor({})
    runs["supervisor with the paper's quadruped on ramps, heading held"] = _with_supervisor({"climb_gait": 1})
    return runs


def walk(scenario: Scenario, label: str) -> dict:
    system = resolve(scenario)
    finish: dict[str, float] = {}
    changes: list[float] = []
    supervised = bool(system.of_kind("supervisor"))
    last = {"gait": None}

    def watch(master: object) -> bool:
        x = float(master.get("robot", "base_position")[0])
        if "t" not in finish and x >= FINISH_X_M:
            finish["t"] = master.time_s
        if supervised:
            gait = int(master.get("supervisor", "gait"))
            if last["gait"] is not None and gait != last["gait"]:
                changes.append(master.time_s)
            last["gait"] = gait
        return "t" in finish                     # stop at the finish line

    result = run_scenario(system, STOP_S, log=False, controller=watch)
    m = result.main_metrics
    return {"label": label, "finish_s": finish.get("t", math.nan), "distance_m": m.distance_m,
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
    fixed = {"easy_gait": gait, "climb_gait": gait, "slow_gait": gait}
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
        finish = f"{r['finish_s']:.1f} s" if not math.isnan(r["finish_s"]) else f"not in {STOP_S:g} s"
        lines.append(f"| {r['label']} | {finish} | {r['distance_m']:.2f} m | {r['energy_j']:.1f} J | "
                     f"{r['cost_of_transport']:.2f} | {r['gait_changes']} | {'yes' if r['fell'] else 'none'} |")
    lines += ["", "| terrain | " + " | ".join(f"{g.name} open / held" for g in GAITS) + " |",
              "|---|" + "---|" * len(GAITS)]
    for terrain, row in straight.items():
        cells = [f"{row[g.name]['open']['v']:.2f} ({row[g.name]['open']['drift']:+.0f}) / "
                 f"{row[g.name]['held']['v']:.2f} ({row[g.name]['held']['drift']:+.0f})" for g in GAITS]
        lines.append(f"| {terrain} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    course = [walk(scenario, label) for label, scenario in course_runs().items()]
    straight = straight_line()
    print(markdown(course, straight))
    if args.json:
        args.json.write_text(json.dumps({"course": course, "straight": straight}, indent=1, default=float))


if __name__ == "__main__":
    main()
