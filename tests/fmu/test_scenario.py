"""Scenario files: the shipped ones resolve; every typical mistake gets a clear message with its key path."""

from __future__ import annotations

import pytest

from components.errors import ScenarioError
from cosim.scenario import load_scenario
from cosim.system import resolve
from tests.helpers import ROOT
from tests.unit.test_scenario import CONNECTION, VALID, _edit

SCENARIOS = sorted((ROOT / "scenarios").glob("*.toml"))


#: Mistakes that need the FMUs' model descriptions to see.
RESOLVE_MISTAKES = [
    ("unknown fmu name", _edit('fmu = "cpg"', 'fmu = "cgp"'), "is neither a component", "components.cpg.fmu"),
    ("missing fmu file", _edit('fmu = "cpg"', 'fmu = "missing.fmu"'), "does not exist", "components.cpg.fmu"),
    ("unknown parameter", _edit("inputs = { gait = 0, mu = 2.0 }", "parameters = { alpah = 1.0 }"),
     "cpg has no variable 'alpah' (did you mean alpha", "components.cpg.parameters.alpah"),
    ("out of range", _edit("inputs = { gait = 0, mu = 2.0 }", "parameters = { alpha = -1.0 }"),
     "alpha = -1.0 is below its minimum 0", "components.cpg.parameters.alpha"),
    ("parameter given as an input", _edit("inputs = { gait = 0, mu = 2.0 }", "inputs = { alpha = 1.0 }"),
     "is a parameter, not an input; put it under parameters", "components.cpg.inputs.alpha"),
    ("array size", _edit("inputs = { gait = 0, mu = 2.0 }", "parameters = { q_offset = [0.0, 1.0] }"),
     "q_offset holds 18 value(s), got 2", "components.cpg.parameters.q_offset"),
    ("bool for a number", _edit("mu = 2.0", "mu = true"), "mu is Float64, got True", "components.cpg.inputs.mu"),
    ("fraction for an integer", _edit("gait = 0", "gait = 1.5"), "gait is an integer", "components.cpg.inputs.gait"),
    ("unknown variable in a connection", _edit('from = "cpg.q_ref"', 'from = "cpg.q_reff"'),
     "cpg has no variable 'q_reff' (did you mean q_ref", "connections[0].from"),
    ("output to output", _edit('to = "robot.q_ref"', 'to = "robot.q"'),
     "robot.q is an output; a connection ends at an input", "connections[0].to"),
    ("from an input", _edit(CONNECTION, 'from = "robot.q_ref"\nto = "cpg.q_ref"'),
     "robot.q_ref is an input; a connection starts at an output", "connections[0].from"),
    ("unit mismatch", _edit(CONNECTION, 'from = "cpg.duty_factor"\nto = "robot.q_ref[0]"'),
     "unit mismatch: cpg.duty_factor is in no unit, robot.q_ref[0] in rad", "connections[0]"),
    ("size mismatch", _edit('from = "cpg.q_ref"', 'from = "cpg.q_ref[0]"'),
     "size mismatch: cpg.q_ref[0] has 1 value(s), robot.q_ref 18", "connections[0]"),
    ("index out of range", _edit(CONNECTION, 'from = "cpg.q_ref[18]"\nto = "robot.q_ref[0]"'),
     "index out of range (q_ref holds 18 values)", "connections[0].from"),
    ("driven twice", VALID + '\n[[connections]]\nfrom = "cpg.q_ref[1]"\nto = "robot.q_ref[1]"\n',
     "robot.q_ref[1] is already driven by connections[0]", "connections[1].to"),
    ("unknown terrain", _edit('terrain = "flat"', 'terrain = "moon"'), "unknown terrain 'moon'",
     "components.robot.terrain"),
    ("terrain on the cpg", _edit('fmu = "cpg"', 'fmu = "cpg"\nterrain = "flat"'),
     "unknown key 'terrain'; cpg has no presets (terrain belongs to: robot)", "components.cpg.terrain"),
    ("misspelt component key", _edit('fmu = "robot"', 'fmu = "robot"\nparamters = {}'),
     "unknown key 'paramters' (did you mean 'parameters'?)", "components.robot.paramters"),
    ("unknown channel", VALID + '\n[logging]\nchannels = ["base", "video"]\n', "unknown channel(s) ['video']",
     "logging.channels"),
]


@pytest.mark.parametrize("case, text, message, key", RESOLVE_MISTAKES, ids=[m[0] for m in RESOLVE_MISTAKES])
def test_resolve_mistakes_are_named(case, text, message, key, cpg_fmu_path, robot_fmu_path, tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ScenarioError) as error:
        resolve(load_scenario(path))
    assert message in str(error.value)
    assert error.value.key_path == key


def test_an_input_nothing_drives_is_a_warning(cpg_fmu_path, robot_fmu_path, tmp_path):
    path = tmp_path / "lonely.toml"
    path.write_text(VALID.split("[[connections]]")[0])
    system = resolve(load_scenario(path))
    assert any("robot.q_ref is an input that nothing drives" in w for w in system.warnings)


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_shipped_scenarios_resolve_without_warnings(path, cpg_fmu_path, robot_fmu_path):
    system = resolve(load_scenario(path))
    assert system.warnings == ()
    expected = ({"cpg", "robot"} | ({"supervisor"} if "supervised" in path.stem else set())
                | ({"leg_mapping"} if "cartesian" in path.stem else set())
                | ({"supervisor", "leg_mapping"} if path.stem.startswith("steep_hill_course") else set()))
    assert {c.model_identifier for c in system.components} == expected


def test_terrain_expands_into_parameters_and_explicit_ones_win(cpg_fmu_path, robot_fmu_path, tmp_path):
    path = tmp_path / "sand.toml"
    path.write_text(_edit('terrain = "flat"', 'terrain = "soft_sand"\nparameters = { friction = 0.3 }'))
    robot = resolve(load_scenario(path)).component("robot")
    assert robot.start_values["granular_model"] == 2            # resistive force theory
    assert robot.start_values["friction"] == 0.3


def test_a_directory_named_as_the_fmu_is_named_as_one(tmp_path):
    """Issue 19 row 9: a directory given as an FMU was reported as not existing."""
    from cosim.scenario import parse_scenario

    unpacked = tmp_path / "unpacked.fmu"
    unpacked.mkdir()
    scenario = parse_scenario(_edit('fmu = "cpg"', f'fmu = "{unpacked}"'), str(tmp_path / "s.toml"))
    with pytest.raises(ScenarioError, match=r"is a directory \(an unpacked FMU\?\); name the .fmu archive") as error:
        resolve(scenario)
    assert error.value.key_path == "components.cpg.fmu"
