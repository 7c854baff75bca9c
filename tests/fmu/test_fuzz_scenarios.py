"""Property-based fuzzing of scenario files: every mutant of a shipped scenario either runs for 0.1 s or
fails with the project's own error, naming where (a key path for a scenario mistake).

Mutations: drop, duplicate and retype keys, swap values between keys, non-finite and extreme
numbers, unknown names, and random bytes in the file. CI runs a fixed budget; the `slow` mark a
longer one."""

from __future__ import annotations

import copy
import math
import tomllib
from pathlib import Path
from typing import Any

import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from components.errors import HexapodError, MasterError, ScenarioError
from cosim.run import run_scenario
from cosim.scenario import load_scenario
from cosim.system import resolve
from tests.helpers import ROOT

SHIPPED = sorted((ROOT / "scenarios").glob("*.toml"))


BASES = {path.stem: tomllib.loads(path.read_text()) for path in SHIPPED}


#: Messages of errors that concern the whole file, not one key.
FILE_LEVEL = ("not valid TOML", "is not UTF-8", "no such file")


EXTREME_NUMBERS = [math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324, 0, -1, 2**63, -(2**63), 2**31, 10**30,
                   0.0, -0.0, 1e-300, 1e300]


ODD_VALUES = [*EXTREME_NUMBERS, "", "x", "robot", "cpg", "../../etc/passwd.fmu", "nope.fmu", True, False, [],
              [1, "a"], [True, 1.0], {}, {"a": 1}, [[1]], "cpg.q_ref[99]", "cpg.q_ref[²]", "robot.q_ref",
              "cpg.q_ref", " ", "\u00e9\u00e8", "a" * 300]


def key_paths(data: Any, prefix: tuple = ()) -> list[tuple]:
    """Every path (tuple of keys and list indices) in a parsed TOML tree."""
    paths = []
    items = data.items() if isinstance(data, dict) else enumerate(data) if isinstance(data, list) else []
    for key, value in items:
        paths.append((*prefix, key))
        paths += key_paths(value, (*prefix, key))
    return paths


def _parent(data: Any, path: tuple) -> Any:
    for key in path[:-1]:
        data = data[key]
    return data


def _get(data: Any, path: tuple) -> Any:
    return _parent(data, path)[path[-1]]


@st.composite
def mutants(draw: st.DrawFn) -> bytes:
    """A shipped scenario, mutated one to three times, as the bytes of a file."""
    data = copy.deepcopy(BASES[draw(st.sampled_from(sorted(BASES)))])
    for _ in range(draw(st.integers(1, 3))):
        paths = key_paths(data)
        operation = draw(st.sampled_from(["drop", "duplicate", "retype", "swap", "odd", "unknown", "rename"]))
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent, key = _parent(data, path), path[-1]
        if operation == "drop":
            del parent[key]
        elif operation == "duplicate" and isinstance(parent, dict):
            parent[f"{key}_{draw(st.integers(0, 9))}"] = copy.deepcopy(parent[key])
        elif operation == "duplicate":
            parent.append(copy.deepcopy(parent[key]))
        elif operation == "retype" or operation == "odd":
            parent[key] = copy.deepcopy(draw(st.sampled_from(ODD_VALUES)))
        elif operation == "swap":
            other = draw(st.sampled_from(paths))
            if other[:len(path)] != path and path[:len(other)] != other:   # neither contains the other
                a, b = copy.deepcopy(_get(data, path)), copy.deepcopy(_get(data, other))
                parent[key] = b
                _parent(data, other)[other[-1]] = a
        elif operation == "unknown" and isinstance(parent, dict):
            parent[draw(st.sampled_from(["colour", "gait", "mu", "terrain", "fmu", "robots", "x"]))] = \
                copy.deepcopy(draw(st.sampled_from(ODD_VALUES)))
        elif operation == "rename" and isinstance(parent, dict):
            parent[draw(st.text("abcdefghijklmnopqrstuvwxyz_", min_size=1, max_size=12))] = parent.pop(key)
    try:
        text = tomli_w.dumps(data).encode()
    except (TypeError, ValueError):   # e.g. a mixed array tomli-w refuses: use the unmutated file
        text = tomli_w.dumps(BASES["tripod_flat"]).encode()
    if draw(st.booleans()) and draw(st.booleans()):                  # a quarter of them: random bytes too
        position = draw(st.integers(0, len(text)))
        text = text[:position] + draw(st.binary(min_size=1, max_size=8)) + text[position:]
    return text


def check_mutant(text: bytes, tmp_path: Path) -> str:
    """Run one mutant; 'ran' or the error's message. Raises AssertionError for a failure of the wrong kind."""
    path, log_path = tmp_path / "mutant.toml", tmp_path / "mutant.mcap"
    path.write_bytes(text)
    log_path.unlink(missing_ok=True)
    system = None
    try:
        system = resolve(load_scenario(path))
        start = system.scenario.experiment.start_s
        run_scenario(system, start + 0.1, log_path=log_path)     # the logging path too, to a safe place
        return "ran"
    except ScenarioError as error:
        assert error.key_path or any(f in error.message for f in FILE_LEVEL), str(error)
        return str(error)
    except MasterError as error:           # a run-time failure of a valid file names the component and time
        assert error.component and f"t = {error.time_s:.6g} s" in str(error), str(error)
        return str(error)
    except HexapodError as error:          # anything else of ours names the file or the FMU it concerns
        names = [c.name for c in system.components] if system else []
        assert str(path) in str(error) or any(name in str(error) for name in names), str(error)
        return str(error)


def _fuzz(examples: int):  # noqa: ANN202 - a decorator
    return settings(max_examples=examples, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


@_fuzz(120)
@given(text=mutants())
def test_mutated_scenarios_run_or_fail_with_a_key_path(text: bytes, tmp_path, cpg_fmu_path, robot_fmu_path):
    check_mutant(text, tmp_path)


def test_the_fuzzer_reaches_both_outcomes(tmp_path, cpg_fmu_path, robot_fmu_path):
    """The mutants are neither all valid nor all rejected (else the property above would say little)."""
    outcomes = []

    @_fuzz(40)
    @given(text=mutants())
    def collect(text: bytes) -> None:
        outcomes.append(check_mutant(text, tmp_path))

    collect()
    assert 0 < outcomes.count("ran") < len(outcomes)
