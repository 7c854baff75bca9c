"""The generated CPG FMU: FMI validity, standalone simulation, state, reset, rejection of bad values."""

from __future__ import annotations

import subprocess
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

from components.cpg.equations import CpgParameters, casadi_functions, numeric_coefficients, numeric_pattern
from components.cpg.gaits import GAIT_BY_NAME
from components.cpg.verification import phase_errors_deg
from components.errors import FmuCallError
from components.fmi3.importer import FmuInstance


def test_validate_fmu_has_no_problems(cpg_fmu_path: Path):
    assert validate_fmu(str(cpg_fmu_path)) == []


def test_binary_is_self_contained(cpg_fmu_path: Path, tmp_path: Path):
    with zipfile.ZipFile(cpg_fmu_path) as archive:
        archive.extract("binaries/x86_64-linux/cpg.so", tmp_path)
    dynamic = subprocess.run(["readelf", "-d", str(tmp_path / "binaries/x86_64-linux/cpg.so")],
                             capture_output=True, text=True, check=True).stdout
    needed = {line.split("[")[1].rstrip("]") for line in dynamic.splitlines() if "(NEEDED)" in line}
    assert needed <= {"libm.so.6", "libc.so.6"}
    assert "RPATH" not in dynamic and "RUNPATH" not in dynamic


def test_simulate_fmu_standalone(cpg_fmu_path: Path):
    result = fmpy.simulate_fmu(str(cpg_fmu_path), stop_time=4.0, output_interval=0.01,
                               start_values={"gait": 1}, output=["q_ref", "x"])
    assert result["q_ref"].shape == (401, 18)
    assert np.all(np.isfinite(result["q_ref"]))
    # hips oscillate with the body amplitude (about 1): x spans [-1, 1] over two periods
    assert result["x"][:, 0].max() == pytest.approx(1.0, abs=0.01)
    assert result["x"][:, 0].min() == pytest.approx(-1.0, abs=0.01)


def test_fmu_matches_casadi_reference(cpg_fmu_path: Path):
    params = CpgParameters(gait="quadruped", mu=1.7, phi_hk_rad=1.0)
    step = casadi_functions()["cpg_step"]
    p = numeric_coefficients(params)
    z = numeric_pattern(params)
    with FmuInstance(cpg_fmu_path) as cpg:
        cpg.initialize(0.0, {"gait": 1, "mu": 1.7, "phi_hk": 1.0})
        for n in range(1, 301):
            cpg.do_step_to(n * 0.01)
            for _ in range(10):
                z = np.array(step(z, p, 1e-3), dtype=float).ravel()
        np.testing.assert_allclose(cpg.get("x"), z[0:36:2], rtol=0, atol=1e-9)
        np.testing.assert_allclose(cpg.get("y"), z[1:36:2], rtol=0, atol=1e-9)


def _run(cpg: FmuInstance, steps: int, h: float = 0.01) -> np.ndarray:
    rows = []
    for _ in range(steps):
        cpg.do_step_to(cpg.time_s + h)
        rows.append(np.concatenate([cpg.get("x"), cpg.get("y"), cpg.get("q_ref")]))
    return np.array(rows)


def test_state_save_restore_is_bit_identical(cpg_fmu_path: Path):
    with FmuInstance(cpg_fmu_path) as cpg, FmuInstance(cpg_fmu_path, "second") as other:
        cpg.initialize()
        _run(cpg, 100)
        saved, saved_time = cpg.get_state(), cpg.time_s
        cpg.set("mu", 1.5)
        reference = _run(cpg, 200)
        cpg.set_state(saved, saved_time)
        assert cpg.get("mu") == 2.0  # inputs are part of the state
        cpg.set("mu", 1.5)
        assert np.array_equal(_run(cpg, 200), reference)
        # a serialized state moves to another instance of the same FMU
        other.initialize()
        other.set_state(saved, saved_time)
        other.set("mu", 1.5)
        assert np.array_equal(_run(other, 200), reference)


def test_reset_gives_a_bit_identical_rerun(cpg_fmu_path: Path):
    with FmuInstance(cpg_fmu_path) as cpg:
        cpg.initialize(0.0, {"gait": 2})
        first = _run(cpg, 150)
        cpg.reset()
        cpg.initialize(0.0, {"gait": 2})
        assert np.array_equal(_run(cpg, 150), first)


@pytest.mark.parametrize("name, value, message", [
    ("omega", -1.0, "omega = -1 is below its minimum 0"),
    ("gait", 4, "gait = 4 is above its maximum 3"),
    ("gait", -1, "gait = -1 is below its minimum 0"),
    ("mu", float("nan"), "mu = nan is not finite"),
    ("x", np.zeros(18), "cannot set x: it is an output"),
])
def test_bad_values_are_rejected_with_a_logged_error(cpg_fmu_path: Path, name, value, message):
    with FmuInstance(cpg_fmu_path) as cpg:
        with pytest.raises(FmuCallError) as error:
            cpg.set(name, value)
        assert message in str(error.value)
        assert error.value.status == 3  # fmi3Error
        cpg.initialize()  # the instance is still usable after a rejected value
        cpg.do_step_to(0.01)


@pytest.mark.parametrize("parameters, message", [
    ({"omega": 0.0}, "must all be positive"),
    ({"integrator_step": 0.01}, "is unstable for alpha/beta"),
    ({"transition_rate_limit": 0.0}, "transition_rate_limit (0) > 0"),
])
def test_bad_parameter_combinations_fail_initialization(cpg_fmu_path: Path, parameters, message):
    with FmuInstance(cpg_fmu_path) as cpg:
        with pytest.raises(FmuCallError) as error:
            cpg.initialize(0.0, parameters)
        assert error.value.function == "fmi3ExitInitializationMode"
        assert message in str(error.value)


def test_fixed_parameter_cannot_change_after_initialization(cpg_fmu_path: Path):
    with FmuInstance(cpg_fmu_path) as cpg:
        cpg.initialize()
        with pytest.raises(FmuCallError, match="fixed parameter"):
            cpg.set("topology", 1)
        cpg.set("k", 0.2)  # a tunable parameter: allowed


def test_unstable_mu_at_run_time_is_an_error_not_a_crash(cpg_fmu_path: Path):
    with FmuInstance(cpg_fmu_path) as cpg:
        cpg.initialize()
        cpg.set("mu", 9.0)  # h * 2 alpha mu^2 = 16 > 2.78
        with pytest.raises(FmuCallError, match="unstable"):
            cpg.do_step_to(0.01)


def test_gait_switch_converges_to_the_new_pattern(cpg_fmu_path: Path):
    with FmuInstance(cpg_fmu_path) as cpg:
        cpg.initialize(0.0, {"gait": 0})
        cpg.do_step_to(5.0)
        cpg.set("gait", GAIT_BY_NAME["quadruped"].index)
        for n in range(1, 41):
            cpg.do_step_to(5.0 + 10.0 * n)
        errors = phase_errors_deg(cpg.get("x"), cpg.get("y"), "quadruped", np.pi / 2)
        assert max(errors.values()) < 1.0
        assert cpg.get("duty_factor") == pytest.approx(0.75, abs=1e-9)


def test_wrong_instantiation_token_is_refused(cpg_fmu_path: Path, tmp_path: Path):
    broken = tmp_path / "cpg.fmu"
    with zipfile.ZipFile(cpg_fmu_path) as source, zipfile.ZipFile(broken, "w") as target:
        for item in source.infolist():
            data = source.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = data.replace(b'instantiationToken="{', b'instantiationToken="{0')
            target.writestr(item, data)
    with pytest.raises(FmuCallError, match="instantiationToken"):
        FmuInstance(broken)


def _q_ref_run(cpg_fmu_path: Path, start: dict, seconds: float, change: dict | None = None) -> tuple[np.ndarray, list]:
    """q_ref every 10 ms (n, 18) and the limb phase error, with `change` set at t = 2 s."""
    q_refs, errors = [], []
    with FmuInstance(cpg_fmu_path, "relock") as cpg:
        cpg.initialize(0.0, start)
        for n in range(1, int(seconds / 0.01) + 1):
            if change and n == 200:
                for name, value in change.items():
                    cpg.set(name, value)
            cpg.do_step_to(n * 0.01)
            q_refs.append(cpg.get("q_ref"))
            errors.append(float(cpg.get("limb_phase_error")))
    return np.array(q_refs), errors


def test_limb_relock_never_acts_on_a_run_with_constant_inputs(cpg_fmu_path: Path):
    """From the pattern with constant inputs the limbs never leave 2 deg: q_ref is bit-identical with and without
    the relock (so every fixed-input scenario and sweep is the bare network's)."""
    on, _ = _q_ref_run(cpg_fmu_path, {"gait": 1, "mu": 2.5, "phi_hk": 1.0}, 20.0)
    off, _ = _q_ref_run(cpg_fmu_path, {"gait": 1, "mu": 2.5, "phi_hk": 1.0, "limb_relock": False}, 20.0)
    assert np.array_equal(on, off)


def test_limb_relock_brings_a_new_phase_to_the_legs_within_two_cycles(cpg_fmu_path: Path):
    """phi_hk 0 -> -120 deg at t = 2 s: within 5 deg in under 4 s with the relock; the bare limb layer (time
    constant about 52 s) is still far off after 20 s."""
    change = {"phi_hk": -2.0943951023931953}
    _, fast = _q_ref_run(cpg_fmu_path, {"phi_hk": 0.0}, 22.0, change)
    _, bare = _q_ref_run(cpg_fmu_path, {"phi_hk": 0.0, "limb_relock": False}, 22.0, change)
    assert max(fast[200 + 400:]) < np.radians(5.0)
    assert bare[-1] > np.radians(45.0)


def _transition_steps(cpg_fmu_path: Path, limit: float | None, step_s: float = 0.01) -> tuple[float, float, np.ndarray]:
    """Tripod -> wave at mu 3, phi_hk 0, steer 0.3 at t = 3 s: q_ref's largest change per 10 ms while the
    transition is under way, its largest difference from an unlimited twin's, and that difference at 12 s."""
    parameters = {"mu": 3.0, "phi_hk": 0.0, "steer": 0.3}
    with FmuInstance(cpg_fmu_path, "limited") as cpg, FmuInstance(cpg_fmu_path, "free") as free:
        cpg.initialize(0.0, parameters | ({"transition_rate_limit": limit} if limit else {}))
        free.initialize(0.0, parameters | {"transition_rate_limit": 1e9})
        previous, during, lag = cpg.get("q_ref"), 0.0, 0.0
        for n in range(1, round(12.0 / step_s) + 1):
            if n == round(3.0 / step_s):
                cpg.set("gait", 2)
                free.set("gait", 2)
            cpg.do_step_to(n * step_s)
            free.do_step_to(n * step_s)
            q_ref = cpg.get("q_ref")
            if cpg.get("in_transition"):
                during = max(during, float(np.abs(q_ref - previous).max()))
            lag = max(lag, float(np.abs(q_ref - free.get("q_ref")).max()))
            previous = q_ref
        np.testing.assert_array_equal(cpg.get("x"), free.get("x"))    # the limit acts on the outputs only
        return during, lag, q_ref - free.get("q_ref")


@pytest.mark.parametrize(("limit", "step_s"), [(None, 0.01), (1.0, 0.01), (None, 0.005)])
def test_a_gait_transition_moves_q_ref_at_most_at_the_rate_limit_and_then_meets_the_network(cpg_fmu_path, limit,
                                                                                             step_s):
    """At mu 3, phi_hk 0, steer 0.3 the unlimited transition moves q_ref 0.20 rad in 10 ms (stroke-and-gaits
    issue); limited, at most transition_rate_limit x the communication step (the default 3.81 rad/s, or 1 rad/s;
    10 or 5 ms), and the lag left at the end closes (to 0 by 12 s)."""
    during, lag, final = _transition_steps(cpg_fmu_path, limit, step_s)
    unlimited, _, _ = _transition_steps(cpg_fmu_path, 1e9, step_s)
    bound = (limit or 3.81) * step_s
    assert bound * 0.9 < during <= bound * (1 + 1e-9) < unlimited
    assert lag > 0.05 and np.all(final == 0.0)


def test_state_save_restore_mid_transition_keeps_the_rate_limits_lag(cpg_fmu_path: Path):
    with FmuInstance(cpg_fmu_path) as cpg:
        cpg.initialize(0.0, {"mu": 3.0, "phi_hk": 0.0})
        _run(cpg, 100)
        cpg.set("gait", 2)
        _run(cpg, 50)
        saved, saved_time = cpg.get_state(), cpg.time_s
        reference = _run(cpg, 300)
        cpg.set_state(saved, saved_time)
        assert np.array_equal(_run(cpg, 300), reference)


def test_an_initialization_after_a_restored_mid_transition_state_starts_without_a_lag(cpg_fmu_path: Path):
    """A state saved in a transition (the rate limit's lag non-zero), restored into a fresh instance, which is
    then initialized: its q_ref is a fresh instance's (exit-initialization clears the lag)."""
    start = {"mu": 3.0, "phi_hk": 0.0, "steer": 0.3}
    with (FmuInstance(cpg_fmu_path, "a") as a, FmuInstance(cpg_fmu_path, "b") as b,
          FmuInstance(cpg_fmu_path, "c") as c):
        a.initialize(0.0, start | {"transition_rate_limit": 1.0})
        for n in range(1, 400):
            if n == 300:
                a.set("gait", 2)
            a.do_step_to(n * 0.01)
        b.set_state(a.get_state(), 0.0)               # its inputs and parameters too: set them back
        b.initialize(0.0, start | {"gait": 0, "transition_rate_limit": 3.81})
        c.initialize(0.0, start)
        np.testing.assert_array_equal(b.get("q_ref"), c.get("q_ref"))


def test_the_mirror_quadruped_is_its_own_mirror_image_half_a_cycle_later(cpg_fmu_path: Path):
    from components.cpg.verification import check_mirror_symmetry

    checks = list(check_mirror_symmetry(cpg_fmu_path))
    assert len(checks) == 2 and all(c.passed for c in checks), [c.value for c in checks]
