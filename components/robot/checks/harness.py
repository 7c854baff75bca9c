"""What the robot checks share: an initialized robot FMU on a terrain, stepping it, the CPG walking it."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from components.fmi3.importer import FmuInstance
from components.robot import fmu as robot_fmu
from components.robot.terrain import (
    PRESETS,
    TerrainParameters,
)

COMMUNICATION_STEP_S = 0.01


def robot_instance(fmu_path: Path, terrain: TerrainParameters = PRESETS["flat"],
                   extra: dict[str, object] | None = None, name: str = "robot_verify") -> FmuInstance:
    """An initialized robot FMU standing on `terrain`."""
    instance = FmuInstance(fmu_path, name)
    parameters: dict[str, object] = {**robot_fmu.terrain_parameters(terrain), **robot_fmu.start_pose_on(terrain)}
    parameters.update(extra or {})
    try:
        instance.initialize(0.0, parameters)
    except BaseException:
        instance.close()
        raise
    return instance


def run_for(instance: FmuInstance, duration_s: float, step_s: float = COMMUNICATION_STEP_S) -> None:
    start_s = instance.time_s
    for n in range(1, int(round(duration_s / step_s)) + 1):
        instance.do_step_to(start_s + n * step_s)


@dataclass(frozen=True)
class WalkResult:
    times_s: np.ndarray          #: (n,)
    base_position_m: np.ndarray  #: (n, 3)
    fallen: bool

    def speed_m_per_s(self, after_s: float = 5.0) -> float:
        """Mean forward (x) speed after the first `after_s` seconds."""
        start = int(np.searchsorted(self.times_s, after_s))
        return float((self.base_position_m[-1, 0] - self.base_position_m[start, 0])
                     / (self.times_s[-1] - self.times_s[start]))


def walk(cpg_path: Path, robot_path: Path, duration_s: float, terrain: TerrainParameters = PRESETS["flat"],
         gait: int = 0, robot_extra: dict[str, object] | None = None) -> WalkResult:
    """The CPG's references drive the robot: a small loop in the master's Gauss-Seidel order (the CPG steps
    first, the robot then takes its newest q_ref), so it agrees with `hexapod run`."""
    times, positions = [], []
    with FmuInstance(cpg_path, "cpg_walk") as cpg, robot_instance(robot_path, terrain, robot_extra) as robot:
        cpg.initialize(0.0, {"gait": gait})          # before initialization: the CPG starts on the gait's pattern
        for n in range(int(round(duration_s / COMMUNICATION_STEP_S))):
            cpg.do_step_to((n + 1) * COMMUNICATION_STEP_S)
            robot.set("q_ref", cpg.get("q_ref"))
            robot.do_step_to((n + 1) * COMMUNICATION_STEP_S)
            times.append((n + 1) * COMMUNICATION_STEP_S)
            positions.append(robot.get("base_position"))
        fallen = bool(robot.get("fallen"))
    return WalkResult(np.array(times), np.array(positions), fallen)


def fmu_state_as_reference(robot: FmuInstance) -> np.ndarray:
    """q (25,) from the FMU's outputs (for starting the reference where the FMU is)."""
    return np.concatenate([robot.get("base_position"), robot.get("base_quaternion"), robot.get("q")])

