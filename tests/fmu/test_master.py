"""The master algorithm: orderings, rollback on Discard, determinism, reset and system state."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from components.errors import MasterError
from cosim.master import Master
from cosim.scenario import load_scenario
from cosim.system import resolve
from tests.fmus.discard_probe.spec import build as build_probe
from tests.helpers import ROOT


@pytest.fixture(scope="module")
def probe_fmu(tmp_path_factory) -> Path:
    return build_probe(tmp_path_factory.mktemp("probe"))


def _system(tmp_path: Path, text: str):
    path = tmp_path / "s.toml"
    path.write_text(text)
    return resolve(load_scenario(path))


def _cpg_probe(probe: Path, step: float, algorithm: str = "gauss-seidel", max_step: float = 1.0,
               halvings: int = 4) -> str:
    return f"""
[experiment]
stop = 1.0
step = {step}
algorithm = "{algorithm}"
max_step_halvings = {halvings}
[components.cpg]
fmu = "cpg"
[components.probe]
fmu = "{probe}"
parameters = {{ max_step = {max_step} }}
[[connections]]
from = "cpg.x[0]"
to = "probe.u"
"""


def test_jacobi_and_gauss_seidel_agree_to_first_order(cpg_fmu_path, probe_fmu, tmp_path):
    """x = int cpg.x[0] dt: Jacobi holds u from t_n, Gauss-Seidel from t_n+1; their gap halves with h."""
    gaps = []
    for step in (0.01, 0.005):
        results = {}
        for algorithm in ("jacobi", "gauss-seidel"):
            with Master(_system(tmp_path, _cpg_probe(probe_fmu, step, algorithm))) as master:
                master.advance(1.0)
                results[algorithm] = master.get("probe", "x")
        gaps.append(abs(results["jacobi"] - results["gauss-seidel"]))
    assert gaps[0] > 1e-4
    assert gaps[0] / gaps[1] == pytest.approx(2.0, rel=0.05)


def test_discarded_steps_are_rolled_back_and_retried_in_halves(cpg_fmu_path, probe_fmu, tmp_path):
    reference = _system(tmp_path, _cpg_probe(probe_fmu, 0.01, max_step=1.0))
    with Master(reference) as master:
        master.advance(1.0)
        cpg_reference = master.get("cpg", "x")
    with Master(_system(tmp_path, _cpg_probe(probe_fmu, 0.01, max_step=0.004))) as master:
        master.advance(1.0)
        # the FMUs' own clocks (their independent variable `time`) after 300 rollbacks and 200 half steps
        assert master.get("cpg", "time") == pytest.approx(1.0, abs=1e-12)
        assert master.get("probe", "time") == pytest.approx(1.0, abs=1e-12)
        rollbacks = [e for e in master.events if e.kind == "rollback"]
        # 0.01 is refused, then each of its 0.005 halves: three rollbacks per communication step
        assert len(rollbacks) == 300 and rollbacks[0].component == "probe"
        assert "longer than max_step" in rollbacks[0].detail
        # the CPG, which had already stepped, was rolled back too (else it would be 10 ms ahead and refuse the
        # retried step); its trajectory differs from the nominal run only by its RK4 sub-steps (2.5 ms pieces)
        np.testing.assert_allclose(master.get("cpg", "x"), cpg_reference, rtol=0, atol=1e-8)


def test_discard_beyond_the_halving_bound_stops_with_a_message(cpg_fmu_path, probe_fmu, tmp_path):
    with Master(_system(tmp_path, _cpg_probe(probe_fmu, 0.01, max_step=0.004, halvings=1))) as master:
        with pytest.raises(MasterError) as error:
            master.step()
    assert error.value.component == "probe" and error.value.time_s == 0.0
    assert "still discarded after 1 step halvings" in str(error.value)
    assert "longer than max_step" in str(error.value)


def test_same_scenario_gives_identical_results(cpg_fmu_path, robot_fmu_path):
    system = resolve(load_scenario(ROOT / "scenarios" / "tripod_flat.toml"))
    runs = []
    for _ in range(2):
        with Master(system) as master:
            master.advance(1.0)
            runs.append((master.get("robot", "base_position"), master.get("robot", "q")))
    assert np.array_equal(runs[0][0], runs[1][0]) and np.array_equal(runs[0][1], runs[1][1])


def test_reset_and_system_state_restore_are_bit_identical(cpg_fmu_path, robot_fmu_path):
    system = resolve(load_scenario(ROOT / "scenarios" / "tripod_flat.toml"))
    with Master(system) as master:
        master.advance(0.5)
        state = master.save_state()
        master.advance(1.0)
        first = master.get("robot", "base_position")
        master.restore_state(state)
        assert master.time_s == pytest.approx(0.5)
        master.advance(1.0)
        assert np.array_equal(master.get("robot", "base_position"), first)
        master.reset()
        assert master.time_s == 0.0
        master.advance(1.0)
        assert np.array_equal(master.get("robot", "base_position"), first)


def test_jacobi_and_gauss_seidel_both_walk_the_robot(cpg_fmu_path, robot_fmu_path):
    system = resolve(load_scenario(ROOT / "scenarios" / "tripod_flat.toml"))
    for algorithm in ("jacobi", "gauss-seidel"):
        with Master(system, algorithm) as master:
            master.advance(5.0)
            assert master.get("robot", "base_position")[0] > 0.2
