"""The gait supervisor (gait-transition issue): alone (inputs in, selector out, hysteresis and dwell), and in the
closed loop robot -> supervisor -> CPG -> robot on the hill course."""

from __future__ import annotations

import numpy as np
import pytest

from components.supervisor.criterion import SupervisorParameters
from components.supervisor.verification import fmu_run, reference_run, synthetic_inputs
from cosim.run import run_scenario
from cosim.scenario import load_scenario
from cosim.system import resolve
from tests.unit.test_supervisor import HILL


@pytest.fixture(scope="module")
def supervisor_fmu_path():
    from components.registry import component

    return component("supervisor").build().path


def test_the_fmu_computes_the_criterion(supervisor_fmu_path):
    inputs = synthetic_inputs(120.0)                   # its stall is at 70-90 s
    np.testing.assert_allclose(fmu_run(supervisor_fmu_path, inputs), reference_run(inputs, SupervisorParameters()),
                               rtol=0, atol=1e-12)


@pytest.mark.slow
def test_the_supervisor_walks_the_hill(cpg_fmu_path, robot_fmu_path, supervisor_fmu_path):
    """It leaves the tripod on the ramp up, comes back on the plateau, leaves it again on the ramp down; no fall,
    q_ref never jumps by more than 0.1 rad in 10 ms (steady walking: 0.038), the heading stays within 15 deg."""
    system = resolve(load_scenario(HILL))
    record: dict[str, list] = {"gait": [], "x": [], "yaw": [], "step": []}
    previous = {"q_ref": None}

    def watch(master) -> bool:
        q_ref = np.asarray(master.get("cpg", "q_ref"))
        if previous["q_ref"] is not None:
            record["step"].append(float(np.abs(q_ref - previous["q_ref"]).max()))
        previous["q_ref"] = q_ref
        record["gait"].append(int(master.get("supervisor", "gait")))
        record["x"].append(float(master.get("robot", "base_position")[0]))
        record["yaw"].append(float(master.get("robot", "base_rpy")[2]))
        return False

    metrics = run_scenario(system, 90.0, log=False, controller=watch).main_metrics
    x, gait = np.array(record["x"]), np.array(record["gait"])
    p = SupervisorParameters()
    assert not metrics.fell and metrics.distance_m > 4.0
    assert (gait[(x > 1.3) & (x < 1.8)] == p.climb_gait).all()          # on the ramp up
    assert (gait[(x > 2.4) & (x < 2.8)] == p.easy_gait).all()           # on the plateau
    assert (gait[(x > 3.4) & (x < 3.8)] == p.climb_gait).all()          # on the ramp down
    assert max(record["step"]) < 0.1
    assert np.degrees(np.abs(record["yaw"])).max() < 15.0          # measured 13 deg, in a transition


def test_analyze_marks_the_gait_changes(cpg_fmu_path, robot_fmu_path, supervisor_fmu_path, tmp_path, monkeypatch):
    """The CPG's registry entry turns the logged gait selector into markers, and every plot of the run gets them:
    the position plot draws them, the footfall diagram shows a panel around each (the pattern change)."""
    from components.cpg.plots import gait_changes
    from components.hooks import InstanceSignals, Series
    from components.robot import plots as robot_plots
    from cosim.log_reader import read_log
    from cosim.plots import plot_all

    synthetic = Series(np.arange(5) * 0.5, {"gait": np.array([0, 0, 2, 2, 0])})
    assert [(m.time_s, m.label) for m in gait_changes(InstanceSignals("cpg", "s", {"cpg": synthetic}))] == \
        [(1.0, "-> wave"), (2.0, "-> tripod")]

    log_path = tmp_path / "hill.mcap"
    run_scenario(resolve(load_scenario(HILL)), 20.0, log_path=log_path)
    seen: dict[str, tuple] = {}
    real = robot_plots.plot_footfalls

    def spy(run, out):
        seen["markers"] = run.markers
        return real(run, out)

    monkeypatch.setattr(robot_plots, "plot_footfalls", spy)
    paths = plot_all([read_log(log_path)], tmp_path / "plots")
    assert {"body_position.png", "footfalls.png", "supervisor.png"} <= {p.name for p in paths}
    markers = seen["markers"]
    assert [m.label for m in markers] == ["-> wave"]                  # onto the ramp (x = 1 m at about 12 s)
    assert 10.0 < markers[0].time_s < 16.0                            # measured 12.62 s


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_the_loop_delays_are_as_documented(algorithm, cpg_fmu_path, robot_fmu_path, supervisor_fmu_path, tmp_path):
    """Gauss-Seidel (cpg, robot, supervisor): the supervisor reads the robot's outputs of the same communication
    point, the CPG the supervisor's of the previous one. Jacobi: every link reads the previous point's outputs."""
    from cosim.master import Master
    from cosim.scenario import load_scenario, scenario_variant

    system = resolve(scenario_variant(load_scenario(HILL), {"experiment.algorithm": algorithm}))
    same_point = algorithm == "gauss-seidel"
    with Master(system) as master:
        for _ in range(300):                            # 3 s: into the walk, the steering active
            before = {"velocity": float(master.get("robot", "base_linear_velocity")[0]),
                      "steer": float(master.get("supervisor", "steer"))}
            master.step()
            after_velocity = float(master.get("robot", "base_linear_velocity")[0])
            assert float(master.get("supervisor", "velocity")) == (after_velocity if same_point
                                                                   else before["velocity"])
            assert float(master.get("cpg", "steer")) == before["steer"]
        assert before["steer"] != 0.0                   # the check saw a live signal


def test_the_fmu_takes_every_branch_as_its_twin_does_with_distinct_parameters(supervisor_fmu_path):
    """Stroke-and-gaits issue, item 5: at the default parameters several pairs are equal (climb and slow gait,
    slow_dwell and min_dwell, the pitch and yaw time constants), so a branch reading the wrong one passed."""
    from components.supervisor.verification import check_branches

    checks = list(check_branches(supervisor_fmu_path))
    assert [c.name.split(":")[0] for c in checks] == [checks[0].name.split(":")[0], "performance criterion"]
    for check in checks:                                # the incline criterion's, then the performance one's
        assert check.passed, (check.name, check.value)


def test_the_fmu_refuses_bad_parameters(supervisor_fmu_path):
    """check_parameters in model.c: each bad start value of verify's refusal check is refused at initialisation."""
    from components.supervisor.verification import check_refusals

    (check,) = check_refusals(supervisor_fmu_path)
    assert check.passed, check.value
