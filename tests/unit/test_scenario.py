"""Scenario files: the shipped ones resolve; every typical mistake gets a clear message with its key path."""

from __future__ import annotations

import json

import pytest

from components.errors import ScenarioError
from cosim.scenario import load_scenario, parse_scenario
from tests.helpers import MINIMAL_SCENARIO

VALID = 'name = "t"\n' + MINIMAL_SCENARIO.replace("stop = 1.0\n", "stop = 1.0\nstep = 0.01\n").replace(
    'fmu = "cpg"\n', 'fmu = "cpg"\ninputs = { gait = 0, mu = 2.0 }\n')


def _edit(old: str, new: str) -> str:
    assert old in VALID
    return VALID.replace(old, new, 1)


CONNECTION = 'from = "cpg.q_ref"\nto = "robot.q_ref"'


#: (case, scenario text, what the message must say, and its key path)
MISTAKES = [
    ("not TOML", "name = ", "not valid TOML", ""),
    ("no experiment", _edit("[experiment]\nstop = 1.0\nstep = 0.01", ""), "is missing (expected a table)",
     "experiment"),
    ("no stop", _edit("stop = 1.0\n", ""), "is missing (expected a number)", "experiment.stop"),
    ("stop before start", _edit("stop = 1.0", "start = 2.0\nstop = 1.0"), "must be after start", "experiment.stop"),
    ("negative step", _edit("step = 0.01", "step = -0.01"), "must be a positive number", "experiment.step"),
    ("huge step", _edit("stop = 1.0\nstep = 0.01", "stop = 100000.0\nstep = 100000.0"), "must be at most 10 s",
     "experiment.step"),
    ("fractional steps", _edit("step = 0.01", "step = 0.3"), "whole number of steps", "experiment.step"),
    ("unknown algorithm", _edit("step = 0.01", 'step = 0.01\nalgorithm = "euler"'),
     "must be one of jacobi, gauss-seidel", "experiment.algorithm"),
    ("misspelt section", VALID + "\n[experimnt]\nstop = 1\n", "unknown key 'experimnt' (did you mean 'experiment'?)",
     "experimnt"),
    ("string for a number", _edit("stop = 1.0", 'stop = "1.0"'), "expected a number, got str", "experiment.stop"),
    ("negative seed", "seed = -1\n" + VALID, "must be an integer from 0 to 2^63 - 1", "seed"),
    ("no components", _edit('[components.cpg]\nfmu = "cpg"\ninputs = { gait = 0, mu = 2.0 }\n[components.robot]\n'
                            'fmu = "robot"\nterrain = "flat"\n[[connections]]\n' + CONNECTION, ""),
     "is missing (expected a table)", "components"),
    ("component without fmu", _edit('fmu = "cpg"\n', ""), "is missing (expected a string)", "components.cpg.fmu"),
    ("unknown connection component", _edit('from = "cpg.q_ref"', 'from = "cpgg.q_ref"'),
     "unknown component 'cpgg' (did you mean 'cpg'?)", "connections[0].from"),
    ("malformed endpoint", _edit('from = "cpg.q_ref"', 'from = "cpg_q_ref"'), "is not of the form",
     "connections[0].from"),
    ("bad index", _edit('from = "cpg.q_ref"', 'from = "cpg.q_ref[x]"'), "the index must be a non-negative integer",
     "connections[0].from"),
    ("logged negative start", _edit("stop = 1.0", "start = -1.0\nstop = 1.0"),
     "a logged run must start at or after 0 s", "experiment.start"),
    ("zero decimation", VALID + "\n[logging]\ndecimation = 0\n", "must be from 1 to 1e+08", "logging.decimation"),
]


@pytest.mark.parametrize("case, text, message, key", MISTAKES, ids=[m[0] for m in MISTAKES])
def test_parse_mistakes_are_named(case, text, message, key):
    with pytest.raises(ScenarioError) as error:
        parse_scenario(text, "bad.toml")
    assert message in str(error.value)
    assert error.value.key_path == key and str(error.value).startswith("bad.toml")


def test_missing_file_is_named(tmp_path):
    with pytest.raises(ScenarioError, match="no such file"):
        load_scenario(tmp_path / "nowhere.toml")


def test_an_unlogged_run_may_start_before_zero():
    """FMI allows any start time; only the MCAP log's unsigned time stamps need t >= 0."""
    text = _edit("stop = 1.0", "start = -1.0\nstop = 1.0") + "\n[logging]\nenabled = false\n"
    assert parse_scenario(text, "ok.toml").experiment.start_s == -1.0


def test_deeply_nested_toml_is_a_scenario_error():
    with pytest.raises(ScenarioError, match="nests arrays or tables too deeply"):
        parse_scenario("a = " + "[" * 5000 + "]" * 5000, "deep.toml")


def test_a_deep_but_parseable_nesting_is_checked_without_recursion():
    """non_finite_keys walks the parsed data without recursion (5000 levels: more than tomllib reads)."""
    from cosim.scenario import non_finite_keys

    data: object = 1.0
    for _ in range(5000):
        data = [data]
    assert non_finite_keys({"a": data}) is None
    assert non_finite_keys({"a": [1.0, {"b": [2.0, float("nan")]}]}) == "a[1].b[1]"


def test_a_fifo_is_refused_without_reading_it(tmp_path):
    """In a thread, so a regression fails here instead of hanging the suite (reading a FIFO blocks)."""
    import os
    import threading

    fifo = tmp_path / "scenario.toml"
    os.mkfifo(fifo)
    outcome: list[BaseException] = []

    def load() -> None:
        try:
            load_scenario(fifo)
        except BaseException as error:  # noqa: BLE001 - what the main thread checks
            outcome.append(error)

    reader = threading.Thread(target=load, daemon=True)
    reader.start()
    reader.join(10)
    assert not reader.is_alive(), "load_scenario blocked reading the FIFO"
    assert isinstance(outcome[0], ScenarioError) and "not a regular file" in str(outcome[0])


def test_a_huge_file_is_refused(tmp_path):
    path = tmp_path / "huge.toml"
    path.write_bytes(b"# " + b"x" * 2**20 + b"\n")
    with pytest.raises(ScenarioError, match="a scenario is a small text file"):
        load_scenario(path)


@pytest.mark.parametrize("name", ["a\x7fb", "left\u202eright", "zero\u200bwidth", "line\u2028sep", "x" * 201,
                                  "\u00e9" * 101, "para\u2029sep", "private\ue000", "unassigned\u0378",
                                  "a/b", "a\\b", "", " ", ".", ".."])
def test_names_that_would_make_bad_file_names_are_refused(name):
    """Issue 19 row 10: DEL, U+2028, U+202E and zero-width characters reached log file names."""
    with pytest.raises(ScenarioError) as error:
        parse_scenario(f"name = {json.dumps(name)}\n" + VALID.split("\n", 1)[1], "bad.toml")
    assert error.value.key_path == "name"


def test_a_name_of_200_bytes_is_accepted():
    assert parse_scenario('name = "' + "x" * 200 + '"\n' + VALID.split("\n", 1)[1]).name == "x" * 200


def test_a_printable_unicode_name_is_accepted():
    name = "s\u00e9quence_\u6b65\u884c"
    assert parse_scenario(f'name = "{name}"\n' + VALID.split("\n", 1)[1]).name == name


@pytest.mark.parametrize("text, endpoint", [
    ("c.x", ("c", "x", None)), ("c.x[3]", ("c", "x", 3)), ("c.body.frame_a.r", ("c", "body.frame_a.r", None)),
    ("c.a[1].b[2]", ("c", "a[1].b", 2)), ("c.der(x)", ("c", "der(x)", None))])
def test_an_endpoint_takes_fmi_names_and_the_last_index(text, endpoint):
    """The variable is everything after the first dot (FMI names have dots and brackets); only a last [i] is an
    index (resolve reads x[1] as a scalar of that name where the FMU has no array x)."""
    from cosim.scenario import TomlTable, parse_endpoint

    found = parse_endpoint(text, TomlTable({}, "s.toml"), "from")
    assert (found.component, found.variable, found.index) == endpoint
