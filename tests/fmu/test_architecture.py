"""The layout's contracts: imports run one way, a component is a folder plus a registry entry, the FMI
importer checks what it needs, FMUs ship sources an importer can rebuild."""

from __future__ import annotations

import ctypes
import re
import zipfile
from pathlib import Path

import numpy as np
import pytest

from components import registry
from components.errors import FmuCallError, ImporterError, ScenarioError
from components.fmi3.importer import FmuInstance, read_description
from components.fmi3.raw import RawFunctions
from components.registry import Component
from cosim.log_reader import read_log
from cosim.run import run_scenario
from cosim.scenario import parse_scenario, scenario_variant
from cosim.system import resolve
from tests.fmus.discard_probe import spec as probe

PROBE_SCENARIO = """
[experiment]
stop = 0.5
[components.cpg]
fmu = "cpg"
[components.robot]
fmu = "robot"
terrain = "flat"
[components.probe]
fmu = "{fmu}"
parameters = {{ x_start = 1.5, max_step = 1.0 }}
inputs = {{ u = 0.0 }}
[[connections]]
from = "cpg.q_ref"
to = "robot.q_ref"
[[connections]]
from = "probe.x"
to = "cpg.mu"
[logging]
directory = "{logs}"
"""


@pytest.fixture(scope="module")
def probe_fmu(tmp_path_factory) -> Path:
    return probe.build(tmp_path_factory.mktemp("probe"))


def _run_with_probe(probe_fmu: Path, tmp_path: Path) -> tuple:
    text = PROBE_SCENARIO.format(fmu=probe_fmu, logs=tmp_path)
    system = resolve(parse_scenario(text, str(tmp_path / "probe.toml")))
    return system, run_scenario(system)


def test_a_registered_third_component_runs_and_is_logged(probe_fmu, tmp_path, cpg_fmu_path, robot_fmu_path):
    registry.register("discard_probe", lambda: Component("discard_probe", probe.spec,
                                                         channels={"state": (("x", "x"), ("rate", "u"))}))
    try:
        system, result = _run_with_probe(probe_fmu, tmp_path)
    finally:
        registry.unregister("discard_probe")
    assert system.component("probe").kind == "discard_probe"
    log = read_log(result.log_path)
    state = log.series["/probe/state"]
    np.testing.assert_array_equal(state["x"], 1.5)                   # x' = u = 0 from x_start
    np.testing.assert_array_equal(log.series["/cpg/cpg"]["mu"], 1.5)  # the probe drives the CPG's amplitude
    assert "/robot/base" in log.series and result.main_metrics.forward_velocity_cm_per_s != 0


def test_an_unknown_fmu_logs_every_output(probe_fmu, tmp_path, cpg_fmu_path, robot_fmu_path):
    system, result = _run_with_probe(probe_fmu, tmp_path)
    assert system.component("probe").kind is None
    log = read_log(result.log_path)
    assert list(log.series["/probe/outputs"].fields) == ["x"]
    assert log.instances()["probe"] is None and log.instances()["robot"] == "robot"


def _rewritten(fmu: Path, out: Path, edit) -> Path:  # noqa: ANN001 - a str -> str function
    with zipfile.ZipFile(fmu) as archive:
        files = {name: archive.read(name) for name in archive.namelist()}
    files["modelDescription.xml"] = edit(files["modelDescription.xml"].decode()).encode()
    with zipfile.ZipFile(out, "w") as archive:
        for name, data in files.items():
            archive.writestr(name, data)
    return out


def test_validate_false_runs_a_non_conforming_fmu_with_a_warning(probe_fmu, tmp_path, cpg_fmu_path, robot_fmu_path):
    """Like pythonfmu3 0.3.4's FMUs: no independent `time` variable, which FMPy's validator refuses."""
    no_time = _rewritten(probe_fmu, tmp_path / "no_time.fmu",
                         lambda xml: re.sub(r'\s*<Float64 name="time"[^>]*/>', "", xml))
    text = PROBE_SCENARIO.format(fmu=no_time, logs=tmp_path)
    with pytest.raises(ScenarioError, match=r"components\.probe\.fmu: .*independent variable.*validate = false"):
        resolve(parse_scenario(text, "probe.toml"))
    system = resolve(scenario_variant(parse_scenario(text, str(tmp_path / "probe.toml")),
                                      {"components.probe.validate": False}))
    assert any("validate = false" in w for w in system.warnings)
    assert run_scenario(system, log=False).simulated_s == pytest.approx(0.5)


def test_an_fmi2_fmu_is_refused_at_resolve(probe_fmu, tmp_path):
    old = _rewritten(probe_fmu, tmp_path / "v2.fmu", lambda xml: xml.replace('fmiVersion="3.0"', 'fmiVersion="2.0"'))
    with pytest.raises(ImporterError, match="an FMI 2.0 FMU; this importer runs FMI 3.0"):
        read_description(old)


def test_the_raw_adapter_says_what_is_missing(probe_fmu, tmp_path):
    with pytest.raises(ImporterError, match="no shared library"):
        RawFunctions.load(tmp_path / "missing.so", 1)
    libm = Path("/lib/x86_64-linux-gnu/libm.so.6")
    if libm.is_file():
        with pytest.raises(ImporterError, match="does not export fmi3DoStep"):
            RawFunctions.load(libm, 1)
    with zipfile.ZipFile(probe_fmu) as archive:
        archive.extractall(tmp_path / "unzipped")
    with pytest.raises(ImporterError, match="not an instance pointer"):
        RawFunctions.load(tmp_path / "unzipped" / "binaries" / "x86_64-linux" / "discard_probe.so", None)


def test_the_importer_steps_on_the_grid_it_is_given(probe_fmu):
    with FmuInstance(probe_fmu) as instance:
        instance.initialize(0.0, {"max_step": 1.0, "x_start": 0.0})
        for n in range(1, 1001):
            instance.do_step_to(n * 0.001)
        # the FMU's own clock (its independent variable) and its integral of u = 1
        assert instance.get("time") == pytest.approx(1.0, abs=1e-12) and instance.get("x") == pytest.approx(1.0,
                                                                                                          abs=1e-12)


def test_the_cpg_fmu_rebuilds_from_its_sources_with_fmpy(cpg_fmu_path, tmp_path):
    """Unzipped, binary removed, rebuilt by FMPy's build_platform_binary from sources/buildDescription.xml:
    the same outputs as the shipped binary."""
    from fmpy.build import build_platform_binary

    unzipped = tmp_path / "cpg"
    with zipfile.ZipFile(cpg_fmu_path) as archive:
        archive.extractall(unzipped)
    for binary in (unzipped / "binaries").rglob("*.so"):
        binary.unlink()
    (tmp_path / "build").mkdir()
    build_platform_binary(str(unzipped), build_dir=str(tmp_path / "build"))
    rebuilt = tmp_path / "cpg_rebuilt.fmu"
    with zipfile.ZipFile(rebuilt, "w") as archive:
        for path in sorted(unzipped.rglob("*")):
            if path.is_file():
                archive.write(path, path.relative_to(unzipped).as_posix())

    def q_ref_after_2_s(path: Path) -> np.ndarray:
        with FmuInstance(path) as cpg:
            cpg.initialize(0.0, {"gait": 1})
            rows = []
            for n in range(1, 201):
                cpg.do_step_to(n * 0.01)
                rows.append(cpg.get("q_ref"))
            return np.array(rows)

    np.testing.assert_allclose(q_ref_after_2_s(rebuilt), q_ref_after_2_s(cpg_fmu_path), rtol=0, atol=1e-12)


def test_the_robot_build_description_names_what_a_rebuild_needs(robot_fmu_path):
    description = read_description(robot_fmu_path)
    configuration = description.buildConfigurations[0]
    sources = configuration.sourceFileSets[0]
    assert sources.language == "C++17" and {"fmi3_shell.c", "model.cpp"} <= set(sources.sourceFiles)
    assert {d.name for d in sources.preprocessorDefinitions} >= {"BOOST_MPL_LIMIT_LIST_SIZE", "NDEBUG"}
    with zipfile.ZipFile(robot_fmu_path) as archive:
        xml = archive.read("sources/buildDescription.xml").decode()
    assert "pinocchio" in xml and "libtinyxml2.so.11" in xml


def test_prepared_calls_of_a_closed_instance_fail_instead_of_using_freed_memory(cpg_fmu_path):
    """Every prepared call shares the instance pointer, set to NULL when the instance is freed: the FMU refuses
    the call (without it a getter read freed memory and doStep crashed the interpreter)."""
    instance = FmuInstance(cpg_fmu_path)
    instance.initialize()
    get, _ = instance.getter("q_ref")
    instance.close()
    with pytest.raises(FmuCallError):
        instance.call(get)
    with pytest.raises(FmuCallError):
        instance.do_step_to(0.01)


def test_a_prepared_call_refuses_a_bare_python_number():
    from ctypes import c_int

    from components.fmi3.raw import PreparedCall

    libc = ctypes.CDLL(None)
    with pytest.raises(TypeError, match="not a ctypes object"):
        PreparedCall("labs", libc.labs, (2**40,))          # without argtypes it would be cut to 32 bits: 0
    libc.labs.restype = ctypes.c_long
    assert PreparedCall("labs", libc.labs, (ctypes.c_long(-(2**40)),))() == 2**40
    assert PreparedCall("abs", libc.abs, (c_int(-3),))() == 3


def test_a_run_without_plots_never_imports_matplotlib(cpg_fmu_path, robot_fmu_path):
    """pyplot costs about a second to import; only `analyze` and the learning plots need it (components/plotting)."""
    import subprocess
    import sys

    from tests.helpers import ROOT

    code = ("import sys; from cosim.run import run_scenario; from cosim.system import load_system; "
            "run_scenario(load_system('scenarios/tripod_flat.toml'), 0.1, log=False); "
            "print('matplotlib' in sys.modules)")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert result.stdout.strip() == "False", result.stdout + result.stderr
