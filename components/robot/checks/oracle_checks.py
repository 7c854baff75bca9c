"""Oracle checks of `hexapod verify robot`: the C++ FMU against its Python reference (reference.py), one step
and 2 s of walking, on every contact law and on courses."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path

import numpy as np

from components.fmi3.importer import FmuInstance
from components.robot import fmu as robot_fmu
from components.robot.checks.harness import (
    COMMUNICATION_STEP_S,
    fmu_state_as_reference,
    robot_instance,
)
from components.robot.reference import ReferenceRobot, RobotConfig, standing_joints_rad
from components.robot.terrain import (
    PRESETS,
    course_from_parameters,
)
from components.verification import Check

ORACLE_STEP_TOLERANCE = 1e-12     # issue #3, section 3


ORACLE_RUN_TOLERANCE = 1e-9       # issue #3 asked 1e-4; measured 1e-15 on every case, walls included


#: The oracle's cases: a terrain, and a course (regions' parameters) or None. The courses change at x = 2 cm, so
#: the middle feet walk onto sand, or (sunk in sand) into the floor's side face, within the 2 s run.
ORACLE_CASES: tuple[tuple[str, str, list | None], ...] = (
    ("flat", "flat", None), ("RFT soft sand", "soft_sand", None), ("Bekker soft sand", "soft_sand_bekker", None),
    ("course: flat then RFT sand", "flat", [{"length": 0.02, "terrain": "flat"}, {"terrain": "soft_sand"}]),
    ("course: RFT sand then flat (a wall)", "soft_sand",
     [{"length": 0.02, "terrain": "soft_sand"}, {"terrain": "flat"}]),
)


def _oracle_pair(terrain_name: str, course: list | None, base_position: np.ndarray,
                 fmu_path: Path) -> tuple[ReferenceRobot, FmuInstance]:
    terrain = PRESETS[terrain_name]
    extra: dict[str, object] = {"base_position_start": base_position}
    course_model = None
    if course is not None:
        values = robot_fmu.course_start_values(course)
        extra.update({k: v for k, v in values.items() if k.startswith("course_")})
        terrain = replace(terrain, rft_zeta_n_per_m3=float(values["rft_zeta"]), bekker_kc=float(values["bekker_kc"]),
                          bekker_kphi=float(values["bekker_kphi"]), bekker_n=float(values["bekker_n"]))
        extra.update({"rft_zeta": terrain.rft_zeta_n_per_m3, "bekker_kc": terrain.bekker_kc,
                      "bekker_kphi": terrain.bekker_kphi, "bekker_n": terrain.bekker_n})
        course_model = course_from_parameters(values)
    reference = ReferenceRobot(RobotConfig(terrain=terrain, course=course_model))
    return reference, robot_instance(fmu_path, terrain, extra)


def check_oracle_step(fmu_path: Path) -> Iterator[Check]:
    """One FMU step from a state in contact vs the Python reference from the same state, on every case."""
    rng = np.random.default_rng(13)
    start = np.array([0.0, 0.0, robot_fmu.default_base_height_m() - 0.005])     # feet 3 mm into the ground
    q_ref = standing_joints_rad() + rng.uniform(-0.2, 0.2, 18)
    worst: dict[str, float] = {}
    for label, terrain, course in ORACLE_CASES:
        for step_s in (1e-3, COMMUNICATION_STEP_S):
            reference, robot = _oracle_pair(terrain, course, start, fmu_path)
            with robot:
                state = reference.initial_state(start, np.zeros(3), standing_joints_rad())
                robot.set("q_ref", q_ref)
                robot.do_step_to(step_s)
                state, tau = reference.step_with_torques(state, q_ref, step_s)
                q_fmu = fmu_state_as_reference(robot)
                qdot, tau_fmu = robot.get("qdot"), robot.get("tau")
            worst[label] = max(worst.get(label, 0.0), np.abs(q_fmu - state.q).max() / np.abs(state.q).max(),
                               np.abs(qdot - state.v[6:]).max() / np.abs(state.v[6:]).max(),
                               np.abs(tau_fmu - tau).max() / np.abs(tau).max())
    largest = max(worst.values())
    yield Check("oracle: one FMU step vs Python reference (q, qdot, applied tau), 1 and 10 ms, in contact",
                "; ".join(f"{k} {v:.1e}" for k, v in worst.items()), f"<= {ORACLE_STEP_TOLERANCE:g} relative",
                "issue #3 section 3; terrain issue (RFT, courses)", largest <= ORACLE_STEP_TOLERANCE,
                {"max_relative": worst})


def check_oracle_run(cpg_path: Path, fmu_path: Path, duration_s: float = 2.0) -> Iterator[Check]:
    """FMU and Python reference side by side for 2 s of CPG tripod references, on every case."""
    start = np.array([0.0, 0.0, robot_fmu.default_base_height_m()])
    worst_by_case: dict[str, float] = {}
    for label, terrain, course in ORACLE_CASES:
        reference, robot = _oracle_pair(terrain, course, start, fmu_path)
        state = reference.initial_state(start, np.zeros(3), standing_joints_rad())
        divergence = []
        with FmuInstance(cpg_path, "cpg_oracle") as cpg, robot:
            cpg.initialize(0.0, {})
            for n in range(1, int(round(duration_s / COMMUNICATION_STEP_S)) + 1):
                q_ref = cpg.get("q_ref").copy()
                robot.set("q_ref", q_ref)
                cpg.do_step_to(n * COMMUNICATION_STEP_S)
                robot.do_step_to(n * COMMUNICATION_STEP_S)
                state = reference.step(state, q_ref, COMMUNICATION_STEP_S)
                divergence.append(max(np.abs(robot.get("base_position") - state.q[:3]).max(),
                                      np.abs(robot.get("q") - state.q[7:]).max()))
        worst_by_case[label] = max(divergence)
    worst = max(worst_by_case.values())
    yield Check("oracle: 2 s of tripod walking, FMU vs reference (base position m, joints rad)",
                "; ".join(f"{k} {v:.1e}" for k, v in worst_by_case.items()), f"<= {ORACLE_RUN_TOLERANCE:g}",
                "issue #3 section 3; terrain issue (RFT, courses)", worst <= ORACLE_RUN_TOLERANCE,
                {"max": worst_by_case})

