"""Courses (terrain issue, section 2): regions along x walked end to end, per-region velocity, and the mistakes a
user can make in a `course = [...]` table."""

from __future__ import annotations

from cosim.run import run_scenario
from cosim.scenario import load_scenario, parse_scenario
from cosim.system import resolve
from tests.helpers import MINIMAL_SCENARIO, ROOT


def test_the_tripod_walks_from_the_floor_onto_the_sand_and_on(cpg_fmu_path, robot_fmu_path):
    """40 s of tripod_flat_to_soft_sand: past the boundary by 30 cm (a foot sunk at the floor's edge once trapped
    the robot at x = 1.15 m), both regions' velocities reported, the sand slower than the floor, no fall."""
    system = resolve(load_scenario(ROOT / "scenarios" / "tripod_flat_to_soft_sand.toml"))
    metrics = run_scenario(system, 40.0, log=False).main_metrics
    assert metrics.distance_m > 1.3 and not metrics.fell
    floor, sand = metrics.regions
    assert floor["time_s"] > 0 and sand["time_s"] > 0
    assert 0 < sand["forward_velocity_cm_per_s"] < floor["forward_velocity_cm_per_s"]


def test_the_hill_course_sets_every_region_and_runs(cpg_fmu_path, robot_fmu_path):
    system = resolve(load_scenario(ROOT / "scenarios" / "hill_course.toml"))
    robot = system.of_kind("robot")[0]
    assert robot.start_values["course_regions"] == 5
    assert list(robot.start_values["course_start"][:5]) == [0.0, 1.0, 2.0, 3.0, 4.0]
    metrics = run_scenario(system, 15.0, log=False).main_metrics
    assert len(metrics.regions) == 5 and metrics.regions[1]["time_s"] > 0    # on the ramp by 15 s


def course_scenario(robot: str) -> str:
    """MINIMAL_SCENARIO with `robot` (a course, or a terrain and course) in place of its flat terrain."""
    return MINIMAL_SCENARIO.replace('terrain = "flat"', robot)


def test_a_course_preset_chooses_the_sub_step_of_its_finest_law(cpg_fmu_path, robot_fmu_path):
    def sub_step(robot: str) -> float:
        return float(resolve(parse_scenario(course_scenario(robot), "c.toml")).of_kind("robot")[0]
                     .start_values["sub_step"])

    assert sub_step('course = [{ length = 1.0 }, { terrain = "soft_sand" }]') == 0.5e-3
    assert sub_step('course = [{ length = 1.0 }, { terrain = "soft_sand_bekker" }]') == 1e-3
    assert sub_step('terrain = "soft_sand_bekker"') == 2e-3
    assert sub_step('terrain = "soft_sand"\nparameters = { sub_step = 0.002 }') == 2e-3   # explicit wins
