"""The `hexapod` command as a user types it."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.helpers import hexapod


def test_version_and_help():
    assert hexapod("--version").stdout.startswith("hexapod ")
    for command in ("build", "verify", "run", "analyze", "export-ssp", "bench", "train", "evaluate", "sweep"):
        result = hexapod(command, "--help")
        assert result.returncode == 0, command
        assert "usage: hexapod" in result.stdout
        if command == "bench":                       # the help lists the groups (bench/suite.py's GROUPS)
            listed = {line.split(":")[0].strip() for line in result.stdout.split("groups:")[1].splitlines()[1:]
                      if ": " in line}
            assert listed == {"co-simulation", "live", "master", "2ms", "defaults", "robot", "mujoco", "reset",
                              "training", "ray", "long-run"}, listed
    refused = hexapod("bench", "--only", "nothing")
    assert refused.returncode == 1 and "invalid choice: 'nothing'" in refused.stderr     # usage errors exit 1 too
    assert len(refused.stderr.strip().splitlines()) == 1, refused.stderr


def test_build_is_cached(cpg_fmu_path):
    result = hexapod("build", "cpg")
    assert result.returncode == 0
    assert "cpg: up to date" in result.stdout


def test_unknown_component_is_a_clear_error():
    result = hexapod("build", "tail")
    assert result.returncode == 1
    assert "unknown component(s) tail" in result.stderr
    assert "Traceback" not in result.stderr


@pytest.mark.slow
def test_verify_cpg_passes_and_writes_json(tmp_path: Path, cpg_fmu_path):
    out = tmp_path / "verify.json"
    result = hexapod("verify", "cpg", "--json", str(out), "--basin-samples", "5")
    assert result.returncode == 0, result.stdout + result.stderr
    assert "0 failed" in result.stdout
    report = json.loads(out.read_text())
    checks = report["components"]["cpg"]["checks"]
    assert report["passed"] and len(checks) >= 30
    names = " ".join(c["name"] for c in checks)
    for topic in ("as printed", "Floquet", "phase locking", "CasADi", "unstable", "basin"):
        assert topic in names


def test_verify_leg_mapping_as_a_user_types_it(tmp_path: Path, robot_fmu_path):
    """Its checks read the robot FMU's URDF: the command builds both and hands the robot's over."""
    out = tmp_path / "verify.json"
    result = hexapod("verify", "leg_mapping", "--json", str(out))
    assert result.returncode == 0, result.stdout + result.stderr
    checks = json.loads(out.read_text())["components"]["leg_mapping"]["checks"]
    assert len(checks) == 6 and all(c["passed"] for c in checks)
    assert "pass" in result.stdout and "[green]" not in result.stdout and "[/]" not in result.stdout  # no raw markup


def test_verify_robot_passes_and_writes_json(tmp_path: Path, cpg_fmu_path, robot_fmu_path):
    out = tmp_path / "verify.json"
    result = hexapod("verify", "robot", "--json", str(out))
    assert result.returncode == 0, result.stdout + result.stderr
    assert "0 failed" in result.stdout
    checks = json.loads(out.read_text())["components"]["robot"]["checks"]
    names = " ".join(c["name"] for c in checks)
    # `verify robot` runs once in the suite: every group of components/robot/verification.py must be in it
    for topic in ("eq. (4)", "eq. (3)", "eq. (6)", "Table 2", "rnea", "power balance", "Lagrangian", "RFT generic form",
                  "RFT mirror", "free fall", "standing", "Bekker", "RFT sand, standing", "slope", "energy balance",
                  "friction cone", "oracle: one FMU step", "oracle: 2 s", "forward speed", "convergence"):
        assert topic in names, topic


@pytest.mark.slow
def test_bench_prints_and_writes_every_figure(tmp_path: Path, cpg_fmu_path, robot_fmu_path):
    """The report's shape; figures that are timings are positive. Differences of timings may be at or below zero
    on a busy machine: they carry their range and say when it includes zero (no test assumes an idle machine)."""
    out = tmp_path / "bench.json"
    result = hexapod("bench", "--quick", "--json", str(out), timeout=1200)
    assert result.returncode == 0, result.stdout + result.stderr
    report = json.loads(out.read_text())
    names = " ".join(f["name"] for f in report["figures"])
    for topic in ("real-time factor, no log", "default logging", "MCAP logging", "bare C++ ABA", "MuJoCo",
                  "episode reset", "master + exchange overhead", "elliptic", "paper schedule", "learner becomes the "
                  "bottleneck", "Ray backend: sweep", "Ray backend: training", "RFT sand at its default"):
        assert topic in names or any(topic in f["baseline_name"] for f in report["figures"]), topic
    differences = [f for f in report["figures"] if f["spread"] is not None]
    assert {f["name"] for f in differences} == {"MCAP logging per logged point (50 Hz)",
                                                "master + exchange overhead per 10 ms step"}
    for figure in report["figures"]:
        assert figure["baseline"] > 0, figure
        if figure["spread"] is None:                     # a timing or a rate: positive however busy the machine
            assert figure["ours"] > 0, figure
    assert "hexapod bench" in result.stdout


def test_an_error_is_one_line_whatever_its_length_and_prints_as_typed(tmp_path: Path):
    """Issue 19 row 9: with stderr not a terminal rich wrapped errors at 160 columns and rendered :codes: as emoji."""
    scenario = tmp_path / ("x" * 150) / ":thumbs_up: [bold]A:B:N[/bold].toml"
    result = hexapod("run", str(scenario))
    assert result.returncode == 1 and len(result.stderr.strip().splitlines()) == 1, result.stderr
    assert str(scenario) in result.stderr and "no such file" in result.stderr


def test_debug_anywhere_and_a_negative_range_without_equals(tmp_path: Path):
    """`--debug` after the subcommand and `--phase -180:90:2` parse (before: usage errors, exit 2)."""
    from tests.helpers import LEARN_FLAT

    result = hexapod("sweep", str(LEARN_FLAT), "--phase", "-180:90:2", "--mu", "1:2:2", "--stop-time", "nan",
                     "--debug", "--out", str(tmp_path / "sweep"))
    assert result.returncode == 1 and "stop time nan s must be finite" in result.stderr, result.stderr
    missing = hexapod("run", str(tmp_path / "missing.toml"), "--debug")
    assert missing.returncode == 1 and "no such file" in missing.stderr


def test_a_log_folder_that_cannot_be_made_is_named_with_its_cause(tmp_path: Path, cpg_fmu_path, robot_fmu_path):
    """Issue 19 row 9: "no free log name after 1000 tries" for a folder that cannot be made."""
    from cosim.scenario import load_scenario, scenario_variant
    from tests.helpers import ROOT

    blocker = tmp_path / "afile"
    blocker.write_text("")
    scenario = tmp_path / "s.toml"
    scenario.write_text(scenario_variant(load_scenario(ROOT / "scenarios" / "tripod_flat.toml"),
                                         {"logging.directory": str(blocker / "logs")}).text)
    result = hexapod("run", str(scenario), "--stop-time", "0.1")
    assert result.returncode == 1, result.stderr
    assert "the log's folder cannot be made (Not a directory)" in result.stderr, result.stderr


@pytest.mark.parametrize("command", [("run", "scenarios/tripod_flat.toml", "--stop-time", "0.1", "--no-log", "--json"),
                                     ("export-ssp", "scenarios/tripod_flat.toml")])
def test_an_existing_output_is_refused_before_the_work_and_a_symlink_never_followed(tmp_path: Path, command,
                                                                                     cpg_fmu_path, robot_fmu_path):
    """Issue 19 row 10: --json followed a symlink and overwrote its target; export-ssp overwrote its archive."""
    target = tmp_path / "victim.txt"
    target.write_text("precious")
    out = tmp_path / "out"
    out.symlink_to(target)
    refused = hexapod(*command, str(out))
    assert refused.returncode == 1 and "exists already" in refused.stderr and "--force" in refused.stderr
    forced = hexapod(*command, str(out), "--force", timeout=1200)
    assert forced.returncode == 0, forced.stderr
    assert target.read_text() == "precious" and not out.is_symlink() and out.stat().st_size > 100
