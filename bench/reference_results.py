"""Reference results, as the FMI Reference FMUs commit theirs: every shipped scenario's `hexapod run --json`
summary (timings left out) and the robot README's gait-by-terrain speeds, committed under scenarios/reference/,
checked by the tests, and the tables of README.md and components/robot/README.md written from them.

    python -m bench.reference_results            # rerun everything, rewrite the files and the tables
    python -m bench.reference_results --tables   # rewrite the tables from the committed files only

A reference records the toolchain it was made with: the compilers' and the numerical packages' versions,
Python and the C library (and, for information, the FMUs' instantiation tokens). On the same toolchain a run
is reproduced bit for bit, whatever the sources, so the test then holds every number to round-off
(`SAME_BUILD_RTOL`): a change of the FMUs' or the master's code that moves any result fails it until the
references are regenerated (say in the commit what moved and why). Another toolchain (a new compiler,
another Pinocchio) changes the last digits of a contact-rich walk, which grow over 20 s, so the test then
holds the headline figures to `OTHER_BUILD_RTOL`.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import platform
from collections.abc import Callable
from pathlib import Path

from components import doc_blocks
from components.cpg.gaits import GAITS
from components.robot.terrain import PRESETS
from cosim.run import RunResult, run_scenario, run_summary
from cosim.scenario import Scenario, load_scenario, scenario_variant
from cosim.system import System, resolve
from cosim.versions import package_version

ROOT = Path(__file__).resolve().parents[1]
REFERENCE_DIR = ROOT / "scenarios" / "reference"
GAIT_TERRAIN = REFERENCE_DIR / "gait_terrain.json"
#: Relative tolerance when the run's toolchain is the reference's: round-off of the JSON numbers only.
SAME_BUILD_RTOL = 1e-12
#: Relative tolerance of the headline figures (forward velocity, per region) on another toolchain.
OTHER_BUILD_RTOL = 0.03
#: Summary keys that are timings or paths of one run, not results: left out of a reference.
UNSTABLE_KEYS = ("wall_s", "setup_s", "real_time_factor", "log", "scenario_path")
#: Packages whose version is part of a reference's toolchain (with the FMUs' tokens, Python and the C library).
PACKAGES = ("pin", "cmeel-eigen", "numpy", "casadi", "fmpy")
#: The gait-by-terrain runs: the CPG's defaults, each terrain preset at its own default sub-step.
GAIT_TERRAIN_BASE = ROOT / "scenarios" / "tripod_flat.toml"
SETTLE_S = 5.0
#: Table 8 of the paper (simulated maximum velocities after DDPG), beside the gait-terrain table.
TABLE_8 = {"flat": "22.27 cm/s (tripod)", "sand_paper": "19.87 (tripod)", "soft_sand": "15.40 (tripod)",
           "soft_sand_bekker": "(the same sand)", "up_slope_10deg": "13.05 (quadruped)"}
TERRAIN_LABELS = {"soft_sand": "soft_sand (RFT)"}


def shipped_run_scenarios() -> list[Path]:
    """Every scenario file that `hexapod run` runs as it is (the learn_* ones are for training)."""
    return [path for path in sorted((ROOT / "scenarios").glob("*.toml")) if not load_scenario(path).learning]


def reference_path(scenario: Path) -> Path:
    return REFERENCE_DIR / f"{scenario.stem}.json"


def toolchain(system: System) -> dict[str, object]:
    """What decides a run's last digits besides the code: the compilers, the numerical packages, Python and the C
    library (`same_toolchain` compares these); and, for information, each FMU's instantiation token."""
    from components.fmi3.build import C_COMPILER, compiler_version
    from components.fmi3.importer import read_description

    return {"compilers": {name: compiler_version(name).splitlines()[0] for name in (C_COMPILER, "g++")},
            "packages": {name: package_version(name) for name in PACKAGES},
            "python": platform.python_version(), "libc": " ".join(platform.libc_ver()),
            "fmus": {c.name: read_description(c.fmu_path).instantiationToken for c in system.components}}


def same_toolchain(a: dict, b: dict) -> bool:
    """Whether two references' toolchains give bit-identical runs of the same code (the FMU tokens left out:
    they change with the sources, and a source change must not move a result unnoticed)."""
    def key(chain: dict) -> dict:
        return {k: v for k, v in chain.items() if k != "fmus"}
    return key(a) == key(b)


def summary(system: System, result: RunResult) -> dict[str, object]:
    """`hexapod run --json`'s summary (cosim.run.run_summary) without its timings and paths."""
    return {k: v for k, v in run_summary(system, result).items() if k not in UNSTABLE_KEYS}


def run_reference(path: Path) -> dict[str, object]:
    """Run a shipped scenario as `hexapod run` does (its whole length; the log changes no result) and describe it."""
    system = resolve(load_scenario(path))
    result = run_scenario(system, log=False)
    return {"source": f"python -m bench.reference_results (hexapod run {path.relative_to(ROOT)} --json, timings "
                      "left out)",
            "scenario_file": str(path.relative_to(ROOT)),
            "scenario_sha256": hashlib.sha256(path.read_bytes()).hexdigest(),
            "toolchain": toolchain(system), **summary(system, result)}


#: The leg mappings of the gait-by-terrain table: the paper's joint mapping (the shipped scenarios'), and the
#: Cartesian one through the leg_mapping FMU (components/leg_mapping/README.md).
MAPPINGS = ("joint", "cartesian")
CARTESIAN_EDITS = {"components.legs.fmu": "leg_mapping", "components.legs.parameters.mapping": 1,
                   "connections": [{"from": "cpg.signals", "to": "legs.signals"},
                                   {"from": "legs.q_ref", "to": "robot.q_ref"}]}


def gait_terrain_scenario(gait_index: int, terrain: str, stop_s: float, mapping: str = "joint") -> Scenario:
    """The tripod_flat scenario with another gait (set before initialization: it starts on its pattern) and
    terrain preset; `mapping` "cartesian" puts the leg_mapping FMU between the CPG and the robot."""
    gait = GAITS[gait_index]
    edits: dict[str, object] = {"components.cpg.inputs.gait": gait_index, "components.robot.terrain": terrain,
                                "experiment.stop": stop_s, "logging.enabled": False}
    if mapping == "cartesian":
        edits.update(CARTESIAN_EDITS)
    return scenario_variant(load_scenario(GAIT_TERRAIN_BASE), edits,
                            name=f"{gait.name}_{terrain}" + ("" if mapping == "joint" else f"_{mapping}"))


def gait_terrain(stop_s: float = 20.0) -> dict[str, object]:
    """Mapping -> terrain -> gait -> the whole run's mean forward velocity (as `hexapod run` prints it), the mean
    over SETTLE_S to the end, falls, drift and the stance feet's slip; with the toolchain."""
    tables: dict[str, dict[str, dict[str, dict[str, float]]]] = {}
    chain: dict[str, object] = {}
    for mapping in MAPPINGS:
        table = tables.setdefault(mapping, {})
        for terrain in PRESETS:
            for gait in GAITS:
                system = resolve(gait_terrain_scenario(gait.index, terrain, stop_s, mapping))
                chain = chain or toolchain(system)
                settle = run_scenario(system, SETTLE_S, log=False).main_metrics
                whole = run_scenario(system, stop_s, log=False).main_metrics
                table.setdefault(terrain, {})[gait.name] = {
                    "whole_cm_per_s": whole.forward_velocity_cm_per_s,
                    "settled_cm_per_s": (whole.distance_m - settle.distance_m) / (stop_s - SETTLE_S) * 100,
                    "fell": whole.fell, "lateral_drift_cm": whole.lateral_drift_m * 100,
                    "stance_slip_mm_per_s": whole.foot_slip_mm_per_s}
    return {"source": "python -m bench.reference_results (tripod_flat.toml with each gait and terrain preset, "
                      "each leg mapping)",
            "stop_s": stop_s, "settle_s": SETTLE_S, "toolchain": chain, "speeds": tables}


# ---------------------------------------------------------------------------- tables


def _velocity(reference: dict) -> str:
    """The README's velocity cell: the whole run's mean; per region for a course."""
    metrics = reference["metrics"]
    regions = [r for r in metrics.get("regions") or [] if r["time_s"] > 0]
    if len(regions) <= 1:
        return f"{metrics['forward_velocity_cm_per_s']:.2f} cm/s"
    per_region = ", ".join(f"{r['forward_velocity_cm_per_s']:.2f} from x = {r['start_x_m']:g} m" for r in regions)
    return f"{metrics['forward_velocity_cm_per_s']:.2f} cm/s ({per_region})"


def scenario_table(references: dict[str, dict]) -> str:
    """README.md's table of the shipped scenarios, from their reference files."""
    lines = ["| scenario | simulated | forward velocity | falls | drift |", "|---|---|---|---|---|"]
    for name, reference in references.items():
        metrics = reference["metrics"]
        fell = f"at {metrics['first_fall_s']:.2f} s" if metrics["fell"] else "none"
        lines.append(f"| `{name}` | {reference['simulated_s']:g} s | {_velocity(reference)} | {fell} | "
                     f"{metrics['lateral_drift_m'] * 100:.1f} cm |")
    return "\n".join(lines)


def gait_terrain_table(reference: dict) -> str:
    """components/robot/README.md's table: every gait on every terrain with each leg mapping, whole run (and from
    SETTLE_S), and the stance slip."""
    gaits = [g.name for g in GAITS]
    mappings = list(reference["speeds"])
    lines = ["| terrain | " + " | ".join(f"{g} ({', '.join(mappings)})" for g in gaits)
             + " | stance slip, tripod (mm/s) | Table 8 (simulated max, after DDPG) |",
             "|---|" + "---|" * (len(gaits) + 2)]

    def cell(row: dict) -> str:
        return f"{row['whole_cm_per_s']:.2f} ({row['settled_cm_per_s']:.2f})" + (" fell" if row["fell"] else "")

    for terrain in reference["speeds"][mappings[0]]:
        rows = [reference["speeds"][m][terrain] for m in mappings]
        cells = [" / ".join(cell(r[g]) for r in rows) for g in gaits]
        slip = " / ".join(f"{r['tripod']['stance_slip_mm_per_s']:.1f}" for r in rows)
        lines.append(f"| {TERRAIN_LABELS.get(terrain, terrain)} | " + " | ".join(cells) + f" | {slip} | "
                     f"{TABLE_8.get(terrain, '-')} |")
    return "\n".join(lines)


def committed_references() -> dict[str, dict]:
    """Scenario name -> its committed reference, in file order."""
    return {path.stem: json.loads(reference_path(path).read_text()) for path in shipped_run_scenarios()}


#: Document -> marker -> the table written between `<!-- reference:MARKER -->` and `<!-- /reference:MARKER -->`.
DOCUMENTS: dict[Path, dict[str, Callable[[], str]]] = {
    ROOT / "README.md": {"scenarios": lambda: scenario_table(committed_references())},
    ROOT / "components" / "robot" / "README.md": {
        "gait-terrain": lambda: gait_terrain_table(json.loads(GAIT_TERRAIN.read_text()))},
}


def documented_table(document: Path, marker: str) -> str | None:
    """The table a document holds between the markers, or None if it has none."""
    return doc_blocks.block(document, "reference", marker)


def write_tables() -> list[Path]:
    for document, tables in DOCUMENTS.items():
        text = document.read_text()
        for marker, render in tables.items():
            text = doc_blocks.replace(text, "reference", marker, render())
        document.write_text(text)
    return list(DOCUMENTS)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.reference_results", description=__doc__.splitlines()[0])
    parser.add_argument("--tables", action="store_true", help="only rewrite the tables from the committed files")
    args = parser.parse_args(argv)
    if not args.tables:
        REFERENCE_DIR.mkdir(parents=True, exist_ok=True)
        for path in shipped_run_scenarios():
            print(f"... {path.name}", flush=True)
            reference_path(path).write_text(json.dumps(run_reference(path), indent=1) + "\n")
        print("... gait-terrain table", flush=True)
        GAIT_TERRAIN.write_text(json.dumps(gait_terrain(), indent=1) + "\n")
    for document in write_tables():
        print(f"tables written: {document.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
