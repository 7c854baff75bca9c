"""Robot FMU benchmark: microseconds per physics sub-step and real-time factor.

    python -m bench.robot [--json PATH]

Baselines measured in the same run: bare Pinocchio in C++ (ABA; CRBA + Cholesky, which the FMU's
linearly implicit step uses; nonlinear effects; the foot Jacobians), the same through `pin`'s Python
bindings, and the Python reference step. Each figure is the median of repeated runs.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import statistics
import subprocess
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import fmpy
import numpy as np
import pinocchio as pin
from fmpy import extract
from rich.console import Console
from rich.table import Table

from components.cpg import fmu as cpg_fmu
from components.errors import BuildError, HexapodError
from components.fmi3.build import C_COMPILER
from components.fmi3.importer import FmuInstance, read_description, variable_refs
from components.fmi3.raw import library_path
from components.robot import fmu as robot_fmu
from components.robot.reference import ReferenceRobot, RobotConfig, standing_joints_rad
from components.robot.urdf import URDF_PATH

HERE = Path(__file__).parent
BUILD_DIR = HERE / ".build"
REPEATS = 5


def median_of(repeats: int, measure: Callable[[], float]) -> float:
    return statistics.median(measure() for _ in range(repeats))


def build_harness() -> Path:
    """Compile robot_dynamics.cpp with the robot FMU's flags, cached by a hash of its inputs."""
    spec = robot_fmu.spec()
    sources = [HERE / "robot_dynamics.cpp", robot_fmu.HERE / "urdf_model.hpp"]
    tinyxml = spec.bundled_libraries[0]
    command = [spec.compiler, *spec.compile_flags, "-I", str(robot_fmu.HERE), str(sources[0]),
               "-o", "{output}", "-L", str(tinyxml.parent), f"-l:{tinyxml.name}", f"-Wl,-rpath,{tinyxml.parent}"]
    digest = hashlib.sha256(repr(command).encode() + b"".join(s.read_bytes() for s in sources)).hexdigest()[:16]
    output = BUILD_DIR / f"robot_dynamics-{digest}"
    if not output.exists():
        print("compiling bench/robot_dynamics.cpp (about a minute) ...")
        _compile_to(output, command)
    return output


def _compile_to(output: Path, command: list[str]) -> None:
    """Run `command` ("{output}" in it) into a partial file renamed to `output` once it succeeded, so that an
    interrupted compile never leaves a binary the cache would take; BuildError if the compiler fails."""
    BUILD_DIR.mkdir(exist_ok=True)
    partial = output.with_name(output.name + ".partial")
    try:
        subprocess.run([part.replace("{output}", str(partial)) for part in command], check=True)
    except (OSError, subprocess.CalledProcessError) as error:
        partial.unlink(missing_ok=True)
        raise BuildError(f"bench/{output.name.split('-')[0]}", "compile", str(error)) from None
    partial.replace(output)


def build_fmu_driver() -> Path:
    """Compile fmu_driver.c (plain C, a second; the C compiler the FMUs are built with), cached by a hash of its
    source and command."""
    source = HERE / "fmu_driver.c"
    command = [C_COMPILER, "-O2", "-std=c11", "-D_POSIX_C_SOURCE=200809L", str(source), "-o", "{output}", "-ldl"]
    digest = hashlib.sha256(repr(command).encode() + source.read_bytes()).hexdigest()[:16]
    output = BUILD_DIR / f"fmu_driver-{digest}"
    if not output.exists():
        _compile_to(output, command)
    return output


def fmu_sub_step_from_c_us(references: np.ndarray, step_s: float, repeats: int = 1) -> list[float]:
    """Microseconds per physics sub-step of the robot FMU stepped from C (bench/fmu_driver.c: one fmi3SetFloat64
    of q_ref and one fmi3DoStep per communication step, no Python in the loop), replaying `references` (n, 18) at
    `step_s`; one figure per repeat (each a fresh instance)."""
    fmu_path = robot_fmu.build().path
    description = read_description(fmu_path)
    vr = variable_refs(description)["q_ref"].value_reference
    with tempfile.TemporaryDirectory(prefix="fmu-driver-") as unpacked:
        extract(str(fmu_path), unpacked)
        library = library_path(unpacked, description.coSimulation.modelIdentifier, fmpy.platform_tuple)
        rows = "\n".join(" ".join(repr(float(x)) for x in row) for row in references)
        run = subprocess.run([str(build_fmu_driver()), str(library), str(Path(unpacked, "resources")) + "/",
                              description.instantiationToken, str(vr), repr(step_s), str(repeats)],
                             input=f"{len(references)} {references.shape[1]}\n{rows}\n", capture_output=True,
                             text=True, check=False)
    if run.returncode != 0:
        raise HexapodError(f"bench/fmu_driver.c failed: {run.stderr.strip()}")
    sub_steps_per_do_step = step_s / RobotConfig().sub_step_s
    return [us / sub_steps_per_do_step for us in json.loads(run.stdout)["us_per_do_step"]]


def cpp_baseline(harness: Path, iterations: int = 20000, repeats: int = REPEATS) -> dict[str, float]:
    runs = [json.loads(subprocess.run([str(harness), str(URDF_PATH), str(iterations)], capture_output=True,
                                      text=True, check=True).stdout) for _ in range(repeats)]
    return {key: statistics.median(run[key] for run in runs) for key in runs[0]}


def python_bindings(iterations: int = 2000) -> dict[str, float]:
    reference = ReferenceRobot()
    model, data = reference.model, reference.data
    q, v, tau = pin.neutral(model), np.full(model.nv, 0.1), np.full(model.nv, 0.2)

    def aba() -> float:
        start = time.perf_counter()
        for _ in range(iterations):
            pin.aba(model, data, q, v, tau)
        return (time.perf_counter() - start) / iterations * 1e6

    state = reference.initial_state(np.array([0, 0, robot_fmu.default_base_height_m() - 0.002]), np.zeros(3),
                                    standing_joints_rad())

    def reference_step() -> float:
        s, n = state, 200
        start = time.perf_counter()
        for _ in range(n):
            s, _ = reference.sub_step(s, standing_joints_rad(), RobotConfig().sub_step_s)
        return (time.perf_counter() - start) / n * 1e6

    return {"aba_python_us": median_of(REPEATS, aba), "reference_sub_step_us": median_of(REPEATS, reference_step)}


def cpg_references(duration_s: float, step_s: float) -> np.ndarray:
    """Tripod references from the CPG FMU, shape (n, 18)."""
    with FmuInstance(cpg_fmu.build().path, "cpg_bench") as cpg:
        cpg.initialize()
        rows = []
        for n in range(1, int(round(duration_s / step_s)) + 1):
            cpg.do_step_to(n * step_s)
            rows.append(cpg.get("q_ref").copy())
    return np.array(rows)


def fmu_sub_step_us(references: np.ndarray, step_s: float) -> float:
    """Microseconds per physics sub-step of the robot FMU alone, replaying `references` (n, 18) at `step_s`."""
    with FmuInstance(robot_fmu.build().path, "robot_bench") as robot:
        robot.initialize()
        start = time.perf_counter()
        for n, q_ref in enumerate(references, start=1):
            robot.set("q_ref", q_ref)
            robot.do_step_to(n * step_s)
        wall = time.perf_counter() - start
    return wall / (len(references) * step_s / RobotConfig().sub_step_s) * 1e6


def fmu_figures(duration_s: float = 10.0) -> dict[str, float]:
    """Robot FMU alone (walking references replayed) at 10 ms and 1 ms communication steps, from Python and
    from C."""
    figures = {}
    for step_s in (0.01, 0.001):
        references = cpg_references(duration_s, step_s)
        sub_step = median_of(REPEATS, lambda references=references, step_s=step_s: fmu_sub_step_us(references,
                                                                                                   step_s))
        figures[f"fmu_sub_step_us_at_{step_s * 1e3:g}ms_exchange"] = sub_step
        figures[f"fmu_real_time_factor_at_{step_s * 1e3:g}ms_exchange"] = RobotConfig().sub_step_s / (sub_step * 1e-6)
        figures[f"fmu_sub_step_us_from_c_at_{step_s * 1e3:g}ms_exchange"] = statistics.median(
            fmu_sub_step_from_c_us(references, step_s, REPEATS))
    return figures


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.robot", description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, help="also write the figures as JSON")
    args = parser.parse_args(argv)
    console = Console()
    with console.status("robot benchmark ..."):
        figures = {**cpp_baseline(build_harness()), **python_bindings(), **fmu_figures()}
    baseline = figures["aba_us"]
    table = Table(title=f"robot FMU, sub-step {RobotConfig().sub_step_s * 1e3:g} ms (median of {REPEATS} runs)")
    for column in ("figure", "value", "x bare C++ ABA"):
        table.add_column(column)
    for name, value in figures.items():
        if name.endswith("_us") or "_us_" in name:
            table.add_row(name, f"{value:.2f} us", f"{value / baseline:.1f}")
        else:
            table.add_row(name, f"{value:.0f}", "")
    console.print(table)
    if args.json:
        args.json.write_text(json.dumps(figures, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
