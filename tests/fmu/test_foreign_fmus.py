"""FMUs no one here wrote the importer for: every FMI 3.0 value type, structural dimensions, a time event inside
doStep and a discard (tests/fmus/all_types, written against the FMI 3.0 headers alone), and every FMU the project
builds, each run bare (`hexapod run MODEL.fmu`) and compared with FMPy at every communication point.

Exactness: both step the FMU on the same grid t0 + n h with the same start values, and FMPy's results and ours
are read through the same FMI getters, so every value must be equal, not close (Int64 and UInt64 included: they
never pass through a float in our log)."""

from __future__ import annotations

import json
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.fmi3 import FMU3Slave

from components.errors import InstabilityError, ScenarioError
from cosim.bare_fmu import default_experiment, scenario_for_fmu
from cosim.log_reader import read_log
from cosim.run import run_scenario
from cosim.scenario import scenario_variant
from cosim.system import resolve
from tests.fmus import all_types
from tests.fmus.discard_probe import spec as probe

NUMERIC_OUTPUTS = ("y_f32", "y_f64", "y_i8", "y_u8", "y_i16", "y_u16", "y_i32", "y_u32", "y_i64", "y_u64", "y_bool",
                   "y_enum", "y_arr", "y_mat", "y_event", "echo_u64", "echo_enum", "echo_shade", "y_stop")
TEXT_OUTPUTS = ("y_str", "y_bin", "echo_str", "echo_bin")


@pytest.fixture(scope="module")
def all_types_fmu(tmp_path_factory) -> Path:
    return all_types.build(tmp_path_factory.mktemp("all_types"))


def _same_points(ours: np.ndarray, theirs: np.ndarray) -> None:
    """The same communication points: MCAP stamps a message in whole nanoseconds, so the log's times are the
    grid's to 1 ns (0.35 is logged for 35 * 0.01 = 0.35000000000000003); the values are compared exactly."""
    np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-9)


def _bare_run(fmu: Path, tmp_path: Path, changes: dict | None = None) -> tuple:
    scenario = scenario_for_fmu(fmu)
    if changes:
        scenario = scenario_variant(scenario, changes)
    system = resolve(scenario)
    result = run_scenario(system, log_path=tmp_path / "run.mcap")
    return system, result, read_log(result.log_path)


def _fmpy_strings(fmu: Path, names: tuple[str, ...], steps: int, step_s: float, n: int | None = None) -> dict:
    """String and Binary outputs at every point through FMPy's own FMI 3.0 wrappers (simulate_fmu records neither);
    with `n`, the structural parameter set in configuration mode first."""
    description = fmpy.read_model_description(str(fmu))
    refs = {v.name: v for v in description.modelVariables}
    unzipped = fmpy.extract(str(fmu))
    slave = FMU3Slave(guid=description.instantiationToken, unzipDirectory=unzipped,
                      modelIdentifier=description.coSimulation.modelIdentifier)
    slave.instantiate()
    if n is not None:
        slave.enterConfigurationMode()
        slave.setUInt64([refs["n"].valueReference], [n])
        slave.exitConfigurationMode()
    slave.enterInitializationMode(startTime=0.0)
    slave.exitInitializationMode()
    found = {name: [] for name in names}
    arrays = {"y_arr": [], "y_mat": []}
    for k in range(steps + 1):
        if k:      # on the grid t0 + n h, as FMPy's simulate_fmu and our master step
            slave.doStep(currentCommunicationPoint=(k - 1) * step_s,
                         communicationStepSize=k * step_s - (k - 1) * step_s)
        for name in names:
            getter = slave.getString if refs[name].type == "String" else slave.getBinary
            found[name].append(getter([refs[name].valueReference])[0])
        size = n if n is not None else 3
        arrays["y_arr"].append(slave.getFloat64([refs["y_arr"].valueReference], nValues=size))
        arrays["y_mat"].append(slave.getInt32([refs["y_mat"].valueReference], nValues=2 * size))
    slave.terminate()
    slave.freeInstance()
    return {**found, **arrays}


def test_every_type_is_logged_and_equals_fmpy_at_every_point(all_types_fmu, tmp_path):
    system, result, log = _bare_run(all_types_fmu, tmp_path)
    series = log.series["/all_types/outputs"]
    assert set(series.fields) == {*NUMERIC_OUTPUTS, *TEXT_OUTPUTS}      # every output but the clock and its variable
    assert sum("is not logged" in w and ("tick (Clock)" in w or "y_clocked" in w) for w in system.warnings) == 2
    start, stop, step = default_experiment(fmpy.read_model_description(str(all_types_fmu)))
    reference = fmpy.simulate_fmu(str(all_types_fmu), stop_time=stop, output_interval=step)
    _same_points(series.times_s, reference["time"])
    for name in NUMERIC_OUTPUTS:
        ours, theirs = series[name], reference[name]
        assert ours.dtype == theirs.dtype or name == "y_enum", name       # FMPy holds an Enumeration as Int64
        np.testing.assert_array_equal(ours, theirs, err_msg=name)
    assert series["y_u64"][-1] == 18_000_000_000_000_000_100      # 2^64 range, not a float's 18000000000000000000
    assert series["y_i64"][1] - series["y_i64"][0] == 1
    # the FMU overwrites a String or Binary value at its next call: a reader that decoded late would read 'XXX'
    strings = _fmpy_strings(all_types_fmu, TEXT_OUTPUTS, len(series) - 1, step)
    for name in TEXT_OUTPUTS:
        assert list(series[name]) == strings[name], name
    assert series["y_str"][3] == "hello 3" and series["y_bin"][3] == b"\x0b\xad\xca\xfe\x03"
    assert series["y_event"][series.times_s < 0.1234].max() == 0 and series["y_event"][-1] == 1   # inside a step


def test_the_schema_says_each_type(all_types_fmu, tmp_path):
    from mcap.reader import make_reader

    _, result, _ = _bare_run(all_types_fmu, tmp_path)
    with result.log_path.open("rb") as stream:
        schema = next(s for s in make_reader(stream).get_summary().schemas.values() if s.name == "hexapod.outputs")
    fields = json.loads(schema.data)["properties"]
    assert fields["y_u64"]["maximum"] == 2**64 - 1 and fields["y_i8"]["minimum"] == -128
    assert fields["y_enum"]["oneOf"] == [{"const": 1, "title": "Red"}, {"const": 2, "title": "Green"},
                                         {"const": 3, "title": "Blue"}]
    assert fields["y_bin"]["contentEncoding"] == "base64" and fields["y_str"]["type"] == "string"
    assert fields["y_mat"]["minItems"] == 2 and fields["y_mat"]["items"]["maxItems"] == 3
    assert {f["fmiType"] for f in fields.values()} >= {"Float32", "UInt64", "Enumeration", "Binary", "String"}


def test_a_structural_parameter_sizes_the_arrays_it_names(all_types_fmu, tmp_path):
    """n is settable in configuration mode only (the FMU refuses it elsewhere): the run enters it, and the arrays,
    their log schema and their values take the new size, equal to FMPy's configured instance."""
    system, _, log = _bare_run(all_types_fmu, tmp_path, {"components.all_types.parameters.n": 5})
    assert system.component("all_types").variables["y_mat"].shape == (2, 5)
    series = log.series["/all_types/outputs"]
    assert series["y_arr"].shape == (len(series), 5) and series["y_mat"].shape == (len(series), 2, 5)
    reference = _fmpy_strings(all_types_fmu, ("y_str",), len(series) - 1, 0.01, n=5)
    np.testing.assert_array_equal(series["y_arr"], np.array(reference["y_arr"]))
    np.testing.assert_array_equal(series["y_mat"].reshape(len(series), -1), np.array(reference["y_mat"]))


def test_scenario_values_of_every_type_are_set_and_checked(all_types_fmu, tmp_path):
    values = {"p_f32": 0.25, "p_i8": -128, "p_u64": 2**64 - 1, "p_i64": -(2**63), "p_str": "grüß", "p_bin": "00ff",
              "p_enum": "Blue", "p_bool": True}
    changes = {f"components.all_types.parameters.{k}": v for k, v in values.items()}
    _, _, log = _bare_run(all_types_fmu, tmp_path, changes)
    series = log.series["/all_types/outputs"]
    assert series["y_u64"][0] == 2**64 - 1 and series["y_i64"][0] == -(2**63) and series["y_i8"][0] == -128
    assert series["y_str"][0] == "grüß 0" and series["y_bin"][0] == b"\x00\xff\x00"
    assert series["y_bool"][0] and series["y_f32"][4] == np.float32(1.0)
    assert series["y_enum"][0] == 3                               # "Blue" set as its value 3, not its index 2
    for key, value, message in (("p_u8", 256, r"256 does not fit UInt8 \(0 to 255\)"),
                                ("p_u64", -1, "does not fit UInt64"),
                                ("p_i32", 1.5, "is an integer"),
                                ("p_f32", 1e39, "does not fit Float32"),
                                ("p_enum", 7, "not an item of its enumeration"),
                                ("p_enum", "Purple", "no item 'Purple'"),
                                ("p_bin", "xyz", "hexadecimal digits"),
                                ("p_bin", "0ba", "hexadecimal digits"),
                                ("p_bin", "0b ad", "hexadecimal digits"),
                                ("p_str", 3, "is a String"),
                                ("n", 0, "below its minimum 1")):
        with pytest.raises(ScenarioError, match=message):
            resolve(scenario_variant(scenario_for_fmu(all_types_fmu), {f"components.all_types.parameters.{key}":
                                                                       value}))


TWO = """[experiment]
stop = 0.1
[components.a]
fmu = "{fmu}"
[components.b]
fmu = "{fmu}"
{connections}
[logging]
directory = "{logs}"
decimation = 1
"""


def _two(fmu: Path, tmp_path: Path, *pairs: tuple[str, str]):  # noqa: ANN202 - a System
    from cosim.scenario import parse_scenario

    connections = "".join(f'[[connections]]\nfrom = "a.{s}"\nto = "b.{t}"\n' for s, t in pairs)
    return resolve(parse_scenario(TWO.format(fmu=fmu, connections=connections, logs=tmp_path),
                                  str(tmp_path / "two.toml")))


def test_connections_of_every_type_carry_their_values(all_types_fmu, tmp_path):
    system = _two(all_types_fmu, tmp_path, ("y_i32", "u_i32"), ("y_f64", "u_f64"), ("y_str", "u_str"),
                  ("y_bin", "u_bin"), ("y_u64", "u_u64"), ("y_enum", "u_enum"))
    log = read_log(run_scenario(system).log_path)
    a, b = log.series["/a/outputs"], log.series["/b/outputs"]
    # Gauss-Seidel: b steps with a's new outputs, so b's y_i32 = p_i32 + a.y_i32 + k; b echoes what it was given
    np.testing.assert_array_equal(b["y_i32"][1:], -2_000_000_000 + a["y_i32"][1:] + np.arange(1, len(b)))
    for output, echo in (("y_str", "echo_str"), ("y_bin", "echo_bin"), ("y_u64", "echo_u64"), ("y_enum", "echo_enum")):
        assert list(b[echo]) == list(a[output]), output
    assert a["y_u64"][-1] > 2**63 and b["echo_u64"].dtype == np.uint64


def test_an_element_connection_of_an_integer_array_carries_its_type(all_types_fmu, tmp_path):
    system = _two(all_types_fmu, tmp_path, ("y_mat[4]", "u_i32"))       # y_mat[1][1] = 100 + 1 + k
    log = read_log(run_scenario(system).log_path)
    a, b = log.series["/a/outputs"], log.series["/b/outputs"]
    np.testing.assert_array_equal(b["y_i32"][1:], -2_000_000_000 + a["y_mat"][1:, 1, 1] + np.arange(1, len(b)))


def test_a_bound_past_a_floats_precision_is_kept_exact(all_types_fmu):
    """u_u64's max is 2^64 - 2: as a float it would round to 2^64 and let 2^64 - 1 through."""
    with pytest.raises(ScenarioError, match="above its maximum 18446744073709551614"):
        resolve(scenario_variant(scenario_for_fmu(all_types_fmu), {"components.all_types.inputs.u_u64": 2**64 - 1}))


@pytest.mark.parametrize("source, target, message", [
    ("y_f64", "u_i32", r"type mismatch: a.y_f64 is Float64, b.u_i32 is Int32 \(a connection joins variables of one "
                       r"type; FMI converts none\)"),
    ("y_enum", "u_shade", r"a.y_enum is an enumeration of \{'Red': 1, 'Green': 2, 'Blue': 3\}, b.u_shade of"),
    ("tick", "u_i32", r"a.tick is Clock; a connection joins variables the importer exchanges outside event mode"),
    ("y_clocked", "u_f64", r"a.y_clocked is a clocked Float64"),
    ("y_u64[0]", "u_u64", r"a.y_u64\[0\]: y_u64 is a scalar; an index picks an element of an array"),
])
def test_a_connection_joins_one_type_only(all_types_fmu, tmp_path, source, target, message):
    with pytest.raises(ScenarioError, match=message):
        _two(all_types_fmu, tmp_path, (source, target))


def test_a_discarded_step_is_halved_and_an_endless_discard_is_a_clean_error(all_types_fmu, tmp_path):
    """Past discard_after the FMU discards steps longer than min_step: the master rolls back and halves (the log
    says so) and the outputs before the discard equal FMPy's; with no step short enough the run ends with an
    error that names the FMU, its log closed."""
    _, result, log = _bare_run(all_types_fmu, tmp_path, {"components.all_types.parameters.discard_after": 0.5})
    rollbacks = [e for e in log.events if e["kind"] == "rollback"]
    assert rollbacks and rollbacks[0]["time_s"] == pytest.approx(0.5)     # the step from 0.5 s ends after it
    reference = fmpy.simulate_fmu(str(all_types_fmu), stop_time=0.5, output_interval=0.01)
    series = log.series["/all_types/outputs"]
    np.testing.assert_array_equal(series["y_u64"][:len(reference)], reference["y_u64"])
    with pytest.raises(InstabilityError, match="all_types.*still discarded after 4 step halvings"):
        _bare_run(all_types_fmu, tmp_path / "again", {"components.all_types.parameters.discard_after": 0.5,
                                                      "components.all_types.parameters.min_step": 0.0})


@pytest.mark.parametrize("name", ["cpg", "robot", "supervisor", "discard_probe"])
def test_each_fmu_we_build_run_bare_equals_fmpy(name, tmp_path, cpg_fmu_path, robot_fmu_path):
    from components.registry import component

    fmu = probe.build(tmp_path) if name == "discard_probe" else component(name).build().path
    changes = {"components.discard_probe.parameters.max_step": 1.0} if name == "discard_probe" else None
    system, _, log = _bare_run(fmu, tmp_path, changes)
    start_values = {"max_step": 1.0} if name == "discard_probe" else {}
    _, stop, step = default_experiment(fmpy.read_model_description(str(fmu)))
    reference = fmpy.simulate_fmu(str(fmu), stop_time=stop, output_interval=step, start_values=start_values)
    compared = []
    for channel in system.components[0].channels:     # a registered FMU logs its groups, a foreign one /outputs
        series = log.series[channel.topic]
        _same_points(series.times_s, reference["time"])
        for field in channel.fields:
            if field.variable.causality == "output":
                np.testing.assert_array_equal(series[field.name], reference[field.variable.name],
                                              err_msg=f"{name}.{field.variable.name}")
                compared.append(field.variable.name)
    assert len(compared) >= {"cpg": 5, "robot": 20, "supervisor": 5, "discard_probe": 1}[name], compared


def test_the_importer_leaves_min_and_max_to_the_fmu_and_checks_what_the_type_holds(all_types_fmu):
    """At run time a value is checked against its type (a silent ctypes wrap would be worse than an error) and the
    FMU checks its own bounds: n = 0 (min 1) reaches the FMU, which refuses it in configuration mode."""
    from components.errors import FmuCallError, HexapodError
    from components.fmi3.importer import FmuInstance

    with FmuInstance(all_types_fmu) as fmu:
        with pytest.raises(FmuCallError, match="n must be 1 to 64"):
            fmu.configure({"n": 0})
    with FmuInstance(all_types_fmu) as fmu:
        fmu.initialize(0.0)
        with pytest.raises(HexapodError, match="does not fit Float32"):
            fmu.convert("p_f32", np.array([1e39]))
        with pytest.raises(HexapodError, match="does not fit Int8"):
            fmu.set("p_i8", 200)
        with pytest.raises(HexapodError, match="does not fit Float32"):
            fmu.set("p_f32", 1e39)                               # a Python float, not through the Float64 path
        fmu.set("u_f64", np.float64(0.5))                         # the scalar fast path
        fmu.do_step_to(0.01)
        assert fmu.get("y_f64") == pytest.approx(2.5 * 0.01 + 0.5) and fmu.get("y_str") == "hello 1"


def test_a_structural_parameter_cannot_change_at_a_reset(all_types_fmu):
    from components.errors import HexapodError
    from cosim.master import Master

    system = resolve(scenario_variant(scenario_for_fmu(all_types_fmu), {"components.all_types.parameters.n": 4}))
    with Master(system) as master:
        master.step()
        with pytest.raises(HexapodError, match="all_types.n is a structural parameter"):
            master.reset({"all_types": {"n": 7}})
        master.reset({"all_types": {"p_i8": 5}})
        assert master.get("all_types", "y_arr").shape == (4,) and master.get("all_types", "y_i8") == 5


@pytest.mark.parametrize("value, message", [(2.5, "n is an integer, got 2.5"), ([3], "sizes arrays"),
                                            (10**7, "at most 1000000")])
def test_a_structural_size_must_be_a_whole_number_within_bounds(all_types_fmu, value, message):
    with pytest.raises(ScenarioError, match=message):
        resolve(scenario_variant(scenario_for_fmu(all_types_fmu), {"components.all_types.parameters.n": value}))


def test_the_default_experiment_is_chosen_as_fmpy_chooses_it():
    from types import SimpleNamespace

    from cosim.bare_fmu import on_grid

    def description(experiment: object, fixed: float | None = None) -> SimpleNamespace:
        return SimpleNamespace(defaultExperiment=experiment,
                               coSimulation=SimpleNamespace(fixedInternalStepSize=fixed))

    from fmpy.simulation import auto_interval

    assert default_experiment(description(None)) == (0.0, 1.0, auto_interval(1.0))     # no experiment: fmpy's rule
    doubled = default_experiment(description(SimpleNamespace(startTime=0, stopTime=100, stepSize=0.01)))
    assert doubled == (0.0, 100.0, 0.16)                   # doubled until at most 1000 steps, as fmpy does
    assert default_experiment(description(SimpleNamespace(startTime=1, stopTime=2, stepSize=0.5), fixed=0.25)) == \
        (1.0, 2.0, 0.25)
    assert on_grid(0.0, 10.0, 0.012) == pytest.approx(10 / 834) and on_grid(0.0, 1.0, 0.01) == 0.01
    thousand = default_experiment(description(SimpleNamespace(startTime=0, stopTime=10, stepSize=0.01)))
    assert thousand == (0.0, 10.0, 0.01)                 # exactly 1000 steps: kept (fmpy doubles past 1000)


def test_run_a_bare_fmu_as_a_user_types_it(all_types_fmu, tmp_path):
    from tests.helpers import hexapod

    summary = tmp_path / "run.json"
    done = hexapod("run", str(all_types_fmu), "--stop-time", "0.105", "--step", "0.01", "--out",
                   str(tmp_path / "run.mcap"), "--json", str(summary))
    assert done.returncode == 0, done.stderr
    assert json.loads(summary.read_text())["simulated_s"] == pytest.approx(0.11)       # moved up to the grid
    plots = hexapod("analyze", str(tmp_path / "run.mcap"), "--out", str(tmp_path / "plots"))
    assert plots.returncode == 0 and sorted(p.name for p in (tmp_path / "plots").iterdir()) == \
        ["all_types_outputs.png", "all_types_outputs_2.png"]                        # 17 numeric fields, 12 a figure
    for args, message in ((("--step", "0"), "the communication step 0 s is outside"),
                          (("--stop-time", "-1"), "is not after the start")):
        failed = hexapod("run", str(all_types_fmu), "--no-log", *args)
        assert failed.returncode == 1 and message in failed.stderr and "Traceback" not in failed.stderr


def test_export_ssp_names_a_type_it_cannot_write(all_types_fmu):
    from components.errors import HexapodError
    from cosim.ssp import ssd_xml

    system = resolve(scenario_variant(scenario_for_fmu(all_types_fmu), {"components.all_types.parameters.p_u64": 5}))
    with pytest.raises(HexapodError, match="all_types.p_u64 is UInt64; this export writes the SSP 1.0 types"):
        ssd_xml(system)


def test_configure_again_after_a_reset_resizes_the_arrays(all_types_fmu):
    from components.fmi3.importer import FmuInstance

    with FmuInstance(all_types_fmu) as fmu:
        fmu.initialize(0.0)
        assert fmu.get("y_arr").shape == (3,)
        fmu.reset()
        fmu.initialize(0.0, {"n": 5})
        assert fmu.get("y_arr").shape == (5,) and fmu.get("y_mat").shape == (10,)


def test_the_stop_time_reaches_the_fmu_and_no_step_passes_it(all_types_fmu):
    from components.errors import HexapodError
    from cosim.master import Master

    system = resolve(scenario_for_fmu(all_types_fmu, step_s=0.01, stop_s=0.05))
    with Master(system, stop_s=0.05) as master:
        assert master.get("all_types", "y_stop") == 0.05
        for _ in range(5):
            master.step()
        with pytest.raises(HexapodError, match="would pass the stop time the FMUs were given, 0.05 s"):
            master.step()
    with Master(system) as master:                        # no stop given (an episode): none is told, none enforced
        assert master.get("all_types", "y_stop") == -1.0
        for _ in range(6):
            master.step()
