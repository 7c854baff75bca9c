"""The robot FMU: FMI validity, self-containment, state, reset, failures, physics, and the oracle."""

from __future__ import annotations

import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from fmpy.validation import validate_fmu

from components.errors import FmuCallError
from components.fmi3.importer import FmuInstance
from components.robot.checks import harness
from components.robot.parameters import TOTAL_MASS_KG
from components.robot.reference import load_model, standing_joints_rad
from components.robot.terrain import PRESETS
from components.robot.urdf import URDF_PATH
from tests.helpers import ROOT

SYSTEM_LIBRARY_DIRS = ("/lib/", "/lib64/", "/usr/lib/", "/usr/lib64/")


def test_validate_fmu_has_no_problems(robot_fmu_path: Path):
    assert validate_fmu(str(robot_fmu_path)) == []


def test_fmu_ships_the_committed_urdf(robot_fmu_path: Path):
    with zipfile.ZipFile(robot_fmu_path) as archive:
        assert archive.read("resources/hexapod.urdf") == URDF_PATH.read_bytes()


def test_binary_is_self_contained(robot_fmu_path: Path, tmp_path: Path):
    with zipfile.ZipFile(robot_fmu_path) as archive:
        archive.extractall(tmp_path)
    binaries = tmp_path / "binaries" / "x86_64-linux"
    dynamic = subprocess.run(["readelf", "-d", str(binaries / "robot.so")], capture_output=True, text=True,
                             check=True).stdout
    assert "[$ORIGIN]" in dynamic
    # resolved with an empty environment: everything is a system library or shipped next to robot.so
    resolved = subprocess.run(["ldd", str(binaries / "robot.so")], capture_output=True, text=True, check=True,
                              env={}).stdout
    for line in resolved.splitlines():
        if "=>" in line:
            target = line.split("=>")[1].split("(")[0].strip()
            assert target.startswith(SYSTEM_LIBRARY_DIRS) or target.startswith(str(binaries)), line
    assert "venv" not in resolved and "cmeel" not in resolved


def _drive(robot: FmuInstance, steps: int, t0: float = 0.0) -> np.ndarray:
    """Sinusoidal references (a walking-like input); the base trajectory, shape (steps, 3)."""
    positions = []
    for n in range(steps):
        t = t0 + n * 0.01
        robot.set("q_ref", standing_joints_rad() + 0.2 * np.sin(2 * np.pi * 0.5 * t + np.arange(18)))
        robot.do_step_to(t + 0.01)
        positions.append(robot.get("base_position").copy())
    return np.array(positions)


def test_a_free_joint_driven_at_full_torque_runs_at_the_datasheet_no_load_speed(robot_fmu_path: Path):
    """In the FMU's multibody dynamics (no gravity, no contact), a hip commanded far away accelerates
    until the back-EMF eats the torque: 59 rpm at 12 V scaled to 7.4 V (AX-12A e-manual, Table 1)."""
    no_load_speed = 59 * 2 * np.pi / 60 * 7.4 / 12
    with FmuInstance(robot_fmu_path) as robot:
        robot.initialize(0.0, {"gravity": 0.0, "base_position_start": [0.0, 0.0, 1.0]})
        q_ref = standing_joints_rad().copy()
        q_ref[3] = 2.5                                   # leg 2's hip, 2.5 rad away: saturated drive
        robot.set("q_ref", q_ref)
        speeds = []
        for n in range(1, 31):
            robot.do_step_to(n * 0.01)
            speeds.append(robot.get("qdot")[3])
    # time constant J / (tau_s / omega_0) ~ 10 ms: settled after 0.1 s; the base's reaction shifts it < 0.5 %
    np.testing.assert_allclose(speeds[10:], no_load_speed, rtol=5e-3)


def test_state_save_restore_is_bit_identical(robot_fmu_path: Path):
    with FmuInstance(robot_fmu_path) as robot:
        robot.initialize()
        _drive(robot, 100)
        state = robot.get_state()
        first = _drive(robot, 50, 1.0)
        robot.set_state(state, 1.0)
        again = _drive(robot, 50, 1.0)
    assert np.array_equal(first, again)


def test_reset_gives_a_bit_identical_rerun(robot_fmu_path: Path):
    with FmuInstance(robot_fmu_path) as robot:
        robot.initialize()
        first = _drive(robot, 100)
        robot.reset()
        robot.initialize()
        again = _drive(robot, 100)
    assert np.array_equal(first, again)


@pytest.mark.parametrize("parameters, message", [
    ({"stall_torque": 0.0}, "stall_torque and no_load_speed must be positive"),
    ({"sub_step": 0.0}, "sub_step must be positive"),
    ({"granular_model": 1, "bekker_n": 0.0}, "the Bekker law needs"),
    ({"granular_model": 2, "rft_zeta": 0.0}, "the RFT law needs"),
])
def test_bad_parameters_fail_initialization_with_a_logged_error(robot_fmu_path: Path, parameters, message):
    with FmuInstance(robot_fmu_path) as robot:
        with pytest.raises(FmuCallError) as error:
            robot.initialize(0.0, parameters)
        assert error.value.function == "fmi3ExitInitializationMode"
        assert message in str(error.value)


def test_out_of_range_value_is_rejected(robot_fmu_path: Path):
    with FmuInstance(robot_fmu_path) as robot:
        with pytest.raises(FmuCallError) as error:
            robot.set("normal_stiffness", -1.0)
        assert "normal_stiffness = -1 is below its minimum 0" in str(error.value)


def test_a_bad_array_element_is_named_and_nothing_is_written(robot_fmu_path: Path):
    with FmuInstance(robot_fmu_path) as robot:
        robot.initialize()
        before = robot.get("q_ref")
        bad = before.copy()
        bad[5] = float("nan")
        with pytest.raises(FmuCallError) as error:
            robot.set("q_ref", bad)
        assert "q_ref[5] = nan is not finite" in str(error.value)
        np.testing.assert_array_equal(robot.get("q_ref"), before)     # checked first, written only if all pass


def test_deep_penetration_is_discarded_and_the_state_kept(robot_fmu_path: Path):
    with FmuInstance(robot_fmu_path) as robot:
        robot.initialize(0.0, {"max_penetration": 1e-5})
        robot.do_step_to(0.01)                       # in the air: fine
        before = robot.get("base_position").copy()
        with pytest.raises(FmuCallError) as error:
            for n in range(2, 100):
                robot.do_step_to(n * 0.01)
        assert error.value.status == 2               # fmi3Discard
        assert "penetrates the ground" in str(error.value) and "max_penetration" in str(error.value)
        assert robot.get("base_position")[2] < before[2]   # it fell, then stopped at the last good step


def test_broken_urdf_fails_instantiation_with_a_message(robot_fmu_path: Path, tmp_path: Path):
    broken = tmp_path / "robot.fmu"
    with zipfile.ZipFile(robot_fmu_path) as source, zipfile.ZipFile(broken, "w") as target:
        for item in source.infolist():
            data = source.read(item)
            if item.filename == "resources/hexapod.urdf":
                data = data.replace(b'type="revolute"', b'type="prismatic"', 1)
            target.writestr(item, data)
    with pytest.raises(FmuCallError) as error:
        FmuInstance(broken)
    assert "type 'prismatic' is not supported" in str(error.value)


def test_missing_urdf_fails_instantiation(robot_fmu_path: Path, tmp_path: Path):
    copy = tmp_path / "robot.fmu"
    shutil.copy(robot_fmu_path, copy)
    with zipfile.ZipFile(robot_fmu_path) as source, zipfile.ZipFile(copy, "w") as target:
        for item in source.infolist():
            if item.filename != "resources/hexapod.urdf":
                target.writestr(item, source.read(item))
    with pytest.raises(FmuCallError) as error:
        FmuInstance(copy)
    assert "cannot read" in str(error.value)


def test_outputs_at_rest(robot_fmu_path: Path):
    with harness.robot_instance(robot_fmu_path) as robot:
        harness.run_for(robot, 2.0)
        np.testing.assert_allclose(robot.get("base_quaternion"), [0, 0, 0, 1], atol=1e-6)
        assert robot.get("foot_contact").all() and not robot.get("fallen")
        assert abs(robot.get("mechanical_power")) < 1e-6
        # eq. (23) terms over a step at rest: no work, torque^2 * 0.01 s
        assert robot.get("step_abs_work") < 1e-8
        assert robot.get("step_torque_squared") == pytest.approx(np.sum(robot.get("tau") ** 2) * 0.01, rel=1e-6)
        model = load_model()
        com = pin.centerOfMass(model, model.createData(), harness.fmu_state_as_reference(robot))
        assert robot.get("potential_energy") == pytest.approx(TOTAL_MASS_KG * 9.81 * com[2], rel=1e-12)
        assert robot.get("kinetic_energy") < 1e-9


def test_falls_on_its_back_when_the_legs_fold(robot_fmu_path: Path):
    with harness.robot_instance(robot_fmu_path) as robot:
        robot.set("q_ref", np.tile([0.0, 1.5, 0.0], 6))    # knees up, legs out: the body drops
        harness.run_for(robot, 2.0)
        assert robot.get("fallen")


@pytest.mark.parametrize("terrain", ["sand_paper", "soft_sand", "soft_sand_bekker", "up_slope_10deg"])
def test_every_terrain_preset_runs(cpg_fmu_path: Path, robot_fmu_path: Path, terrain: str):
    gait = 1 if terrain == "up_slope_10deg" else 0
    result = harness.walk(cpg_fmu_path, robot_fmu_path, 3.0, PRESETS[terrain], gait)
    assert np.isfinite(result.base_position_m).all() and not result.fallen


def test_leg_clearance_matches_the_python_reference_on_a_wide_stroke(cpg_fmu_path, robot_fmu_path, tmp_path):
    """The FMU's leg_clearance (model.cpp) against clearance.leg_clearance on Pinocchio's joint positions of the
    FMU's own pose, every 0.1 s of a walk with the hips at 1.5 x their stroke and 1 Hz (the extended actions'
    corner): the same capsules, the same distance, to 1 um."""
    from components.robot.clearance import leg_clearance
    from components.robot.reference import FOOT_FRAMES
    from cosim.master import Master
    from cosim.scenario import load_scenario, scenario_variant
    from cosim.system import resolve

    system = resolve(scenario_variant(load_scenario(ROOT / "scenarios" / "tripod_flat.toml"),
                                      {"components.cpg.inputs.mu_body": 1.5, "components.cpg.inputs.omega": 6.28}))
    model = load_model()
    data = model.createData()
    knee_ids = [model.getJointId(f"leg{leg}_knee") for leg in range(1, 7)]
    ankle_ids = [model.getJointId(f"leg{leg}_ankle") for leg in range(1, 7)]
    foot_ids = [model.getFrameId(name) for name in FOOT_FRAMES]
    worst, smallest = 0.0, np.inf
    with Master(system) as master:
        for n in range(1, 301):
            master.step()
            if n % 10:
                continue
            q = np.concatenate([master.get("robot", "base_position"), master.get("robot", "base_quaternion"),
                                master.get("robot", "q")])
            pin.framesForwardKinematics(model, data, q)
            knees = np.array([data.oMi[i].translation for i in knee_ids])
            ankles = np.array([data.oMi[i].translation for i in ankle_ids])
            feet = np.array([data.oMf[i].translation for i in foot_ids])
            reference = leg_clearance(knees, ankles, feet)
            worst = max(worst, abs(reference - float(master.get("robot", "leg_clearance"))))
            smallest = min(smallest, reference)
    assert worst < 1e-6
    assert smallest < 0.05           # the legs come close: the comparison is in the range that matters
