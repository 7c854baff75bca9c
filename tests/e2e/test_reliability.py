"""Bad input gets a clear message; the master frees what it made; logs match their schemas and lose nothing."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import jsonschema
import numpy as np
import pytest
from mcap.reader import make_reader

from cosim.log_reader import read_log
from cosim.metrics import log_metrics
from cosim.run import stop_on_grid
from cosim.scenario import parse_scenario
from cosim.system import resolve
from tests.fmu.test_reliability import BASE, _edit
from tests.helpers import ROOT, hexapod

#: (case, file content, the key path and message the error must carry)
BAD_INPUTS = [
    ("stop = inf", _edit("stop = 1.0", "stop = inf"), "experiment.stop: must be a finite number"),
    ("superscript index", _edit('from = "cpg.q_ref"', 'from = "cpg.q_ref[²]"'),
     "connections[0].from: 'cpg.q_ref[²]': the index must be a non-negative integer"),
    ("binary garbage", bytes(range(128, 256)) * 3, "is not UTF-8 text"),
    ("step = 1e-300", _edit("stop = 1.0", "stop = 1.0\nstep = 1e-300"), "experiment.step: must be at least 1e-06 s"),
    ("too many steps", _edit("stop = 1.0", "stop = 1e6\nstep = 1e-3"),
     "experiment.step: (stop - start) / step = 1e+09 communication steps; at most 1e+08"),
    ("mu = nan", _edit('fmu = "cpg"', 'fmu = "cpg"\ninputs = { mu = nan }'),
     "components.cpg.inputs.mu: must be a finite number"),
    ("integrator_step = 0.01", _edit('fmu = "cpg"', 'fmu = "cpg"\nparameters = { integrator_step = 0.01 }'),
     "components.cpg.parameters.integrator_step: the FMU refused its start values at initialization"),
    ("huge integer", _edit("stop = 1.0", f"stop = {10**400}"), "experiment.stop: "),
    ("Int32 overflow", _edit('fmu = "cpg"', 'fmu = "cpg"\ninputs = { gait = 3000000000 }'),
     "components.cpg.inputs.gait: gait = 3000000000 does not fit Int32 (-2147483648 to 2147483647)"),
]


@pytest.mark.parametrize("case, content, expected", BAD_INPUTS, ids=[c[0] for c in BAD_INPUTS])
def test_bad_input_is_one_clear_line(case, content, expected, tmp_path, cpg_fmu_path, robot_fmu_path):
    path = tmp_path / "bad.toml"
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    result = hexapod("run", str(path), "--no-log", timeout=120)
    assert result.returncode == 1 and "Traceback" not in result.stderr, result.stderr
    assert f"{path}: {expected}" in " ".join(result.stderr.split()), result.stderr


@pytest.fixture(scope="module")
def short_log(tmp_path_factory, cpg_fmu_path, robot_fmu_path) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("logs")
    summary = out / "summary.json"
    result = hexapod("run", "scenarios/tripod_flat.toml", "--stop-time", "3.01", "--out", str(out / "run.mcap"),
                     "--json", str(summary))
    assert result.returncode == 0, result.stderr
    return out / "run.mcap", json.loads(summary.read_text())


def test_every_message_matches_its_channel_schema(short_log):
    validators, counts = {}, {}
    with short_log[0].open("rb") as stream:
        for schema, channel, message in make_reader(stream).iter_messages():
            if channel.topic not in validators:
                assert schema.encoding == "jsonschema"
                validators[channel.topic] = jsonschema.Draft202012Validator(json.loads(schema.data))
            validators[channel.topic].validate(json.loads(message.data))
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    assert {"/robot/contacts", "/robot/base", "/cpg/cpg", "/tf", "/robot_description"} <= set(counts)
    assert counts["/robot/base"] == 152           # 0, 0.02, ..., 3.00 at 50 Hz, and the last point 3.01


def test_schemas_carry_types_lengths_units_and_descriptions(short_log):
    with short_log[0].open("rb") as stream:
        summary = make_reader(stream).get_summary()
    schemas = {s.name: json.loads(s.data) for s in summary.schemas.values()}
    contacts = schemas["hexapod.contacts"]["properties"]
    assert contacts["foot_contact"]["items"]["type"] == "boolean" and contacts["fallen"]["type"] == "boolean"
    assert contacts["foot_force"]["minItems"] == 6 and contacts["foot_force"]["items"]["maxItems"] == 3
    assert contacts["foot_force"]["unit"] == "N" and "ground force" in contacts["foot_force"]["description"]
    assert schemas["hexapod.cpg"]["properties"]["gait"]["type"] == "integer"


def test_the_last_point_is_logged_and_run_equals_analyze(short_log):
    log_path, summary = short_log
    assert summary["simulated_s"] == pytest.approx(3.01)
    log = read_log(log_path)
    assert log.series["/robot/base"].times_s[-1] == pytest.approx(3.01)
    found, _ = log_metrics(log)
    assert json.loads(json.dumps(found["robot"].as_dict())) == summary["metrics"]   # same points, same numbers


def test_the_log_records_each_fmus_token(short_log):
    log = read_log(short_log[0])
    components = {name: json.loads(text) for name, text in log.metadata["components"].items()}
    with zipfile.ZipFile(components["robot"]["fmu"]) as archive:
        assert f'instantiationToken="{components["robot"]["token"]}"' in archive.read("modelDescription.xml").decode()
    assert components["cpg"]["kind"] == "cpg" and components["cpg"]["token"].startswith("{")


def test_fixed_links_are_sent_again_for_seeking(short_log):
    with short_log[0].open("rb") as stream:
        with_feet = [message.log_time / 1e9 for _, _, message in make_reader(stream).iter_messages(topics=["/tf"])
                     if b'"leg1_foot"' in message.data]
    assert with_feet[0] == 0.0 and len(with_feet) >= 3 and np.all(np.diff(with_feet) <= 1.0 + 1e-9)


def test_a_stop_time_off_the_grid_is_moved_and_said(cpg_fmu_path, robot_fmu_path):
    result = hexapod("run", "scenarios/tripod_flat.toml", "--stop-time", "0.105", "--no-log")
    assert result.returncode == 0, result.stderr
    assert "stop time 0.105 s is off the 0.01 s communication grid; the run stops at 0.11 s" in \
           " ".join(result.stderr.split())
    system = resolve(parse_scenario(BASE, "ok.toml"))
    assert stop_on_grid(system.scenario.experiment, 0.2).moved is False


@pytest.mark.slow
def test_a_long_run_keeps_flat_memory(cpg_fmu_path, robot_fmu_path):
    """An hour of simulated walking without a log peaks within 1.3x the resident memory of a minute's."""
    def peak_resident_kb(stop_s: float) -> int:
        process = subprocess.Popen([sys.executable, "-m", "hexapod_cli", "run", "scenarios/tripod_flat.toml",
                                    "--stop-time", str(stop_s), "--no-log"], cwd=ROOT, stdout=subprocess.DEVNULL,
                                   stderr=subprocess.DEVNULL)
        _, status, usage = os.wait4(process.pid, 0)
        process.returncode = os.waitstatus_to_exitcode(status)
        assert process.returncode == 0
        return usage.ru_maxrss

    minute, hour = peak_resident_kb(60.0), peak_resident_kb(3600.0)
    assert hour <= 1.3 * minute, (minute, hour)


def test_a_full_disk_during_a_run_is_one_line_and_the_log_reads_up_to_it(tmp_path, cpg_fmu_path, robot_fmu_path):
    """Issue 19 row 7: a full disk was an internal error. RLIMIT_FSIZE (EFBIG) stands in for ENOSPC; it is above
    the robot binary's 1.1 MB so the FMU still unpacks."""
    import resource

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (1_600_000, resource.getrlimit(resource.RLIMIT_FSIZE)[1]))

    log_path = tmp_path / "full.mcap"
    result = subprocess.run([sys.executable, "-m", "hexapod_cli", "run", "scenarios/tripod_flat.toml", "--stop-time",
                             "30", "--out", str(log_path)], capture_output=True, text=True, cwd=ROOT,
                            preexec_fn=limit, timeout=600)
    assert result.returncode == 1 and "internal error" not in result.stderr, result.stderr
    assert "the log cannot be written at t = " in result.stderr and "File too large" in result.stderr
    log = read_log(log_path)
    assert log.truncated and log.series["/robot/base"].times_s[-1] > 1.0
