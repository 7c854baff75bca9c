"""SSP export, run by an independent importer (the ecos engine), against our master."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from cosim.master import Master
from cosim.scenario import load_scenario
from cosim.ssp import run_in_ecos
from cosim.system import resolve
from tests.helpers import ROOT, log_messages

#: ecos's fixed-step algorithm is Jacobi; with the same FMUs and step the two agree to rounding
#: (1.3e-15 measured over 2 s of walking; the bound leaves a factor of 50 for other compilers' rounding).
ECOS_TOLERANCE = 1e-13


@pytest.fixture(scope="module")
def exported(tmp_path_factory, cpg_fmu_path, robot_fmu_path) -> Path:
    out = tmp_path_factory.mktemp("ssp") / "tripod_flat.ssp"
    result = subprocess.run([sys.executable, "-m", "hexapod_cli", "export-ssp", "scenarios/tripod_flat.toml", str(out)],
                            capture_output=True, text=True, cwd=ROOT, timeout=1200)
    assert result.returncode == 0, result.stdout + result.stderr
    return out


@pytest.mark.slow
def test_archive_holds_the_structure_and_the_fmus(exported):
    with zipfile.ZipFile(exported) as archive:
        names = set(archive.namelist())
        ssd = archive.read("SystemStructure.ssd").decode()
    assert {"SystemStructure.ssd", "resources/cpg.fmu", "resources/robot.fmu"} <= names
    assert ssd.count("<ssd:Connection ") == 18 and 'startConnector="q_ref[17]"' in ssd
    assert '<ssv:Parameter name="friction">' in ssd and 'version="1.0"' in ssd


@pytest.mark.slow
def test_ecos_runs_the_ssp_like_our_jacobi_master(exported):
    system = resolve(load_scenario(ROOT / "scenarios" / "tripod_flat.toml"))
    probes = [f"robot::base_position[{i}]" for i in range(3)] + [f"robot::q[{i}]" for i in range(18)]
    steps = 200
    theirs = run_in_ecos(exported, system.scenario.experiment.step_s, steps, probes)
    rows = []
    with Master(system, "jacobi") as master:
        for _ in range(steps):
            master.step()
            rows.append(np.concatenate([master.get("robot", "base_position"), master.get("robot", "q")]))
    ours = np.array(rows)
    assert ours[-1, 0] > 0.05                              # it walked
    assert np.abs(ours - theirs).max() <= ECOS_TOLERANCE


@pytest.mark.slow
def test_scalar_interface_fmus_are_valid(exported, tmp_path):
    from fmpy.validation import validate_fmu

    with zipfile.ZipFile(exported) as archive:
        for name in ("cpg", "robot"):
            archive.extract(f"resources/{name}.fmu", tmp_path)
            path = tmp_path / "resources" / f"{name}.fmu"
            assert validate_fmu(str(path)) == [], name


@pytest.mark.slow
def test_our_export_imported_gives_the_scenarios_log(exported, tmp_path):
    from cosim.run import run_scenario
    from cosim.ssp_import import system_for_ssp

    imported = system_for_ssp(exported)
    assert [c.kind for c in imported.components] == ["cpg", "robot"]      # the registry's array FMUs again
    assert [str(c.source) for c in imported.connections] == ["cpg.q_ref"]  # 18 element connections, merged
    theirs = run_scenario(imported, 1.0, tmp_path / "ssp.mcap").log_path
    ours = run_scenario(resolve(load_scenario(ROOT / "scenarios" / "tripod_flat.toml")), 1.0,
                        tmp_path / "toml.mcap").log_path
    a, b = log_messages(theirs), log_messages(ours)
    assert sorted(a) == sorted(b) and len(b) >= 8
    for topic in b:
        assert a[topic] == b[topic], topic                                   # every message, bit for bit


def _with_ssd(exported: Path, out: Path, edit) -> Path:  # noqa: ANN001 - str -> str
    with zipfile.ZipFile(exported) as source, zipfile.ZipFile(out, "w") as target:
        for item in source.infolist():
            data = source.read(item.filename)
            target.writestr(item, edit(data.decode()) if item.filename == "SystemStructure.ssd" else data)
    return out


@pytest.mark.slow
def test_an_export_from_another_build_runs_the_archives_scalar_fmus(exported, tmp_path):
    import re

    from cosim.log_reader import read_log
    from cosim.run import run_scenario
    from cosim.ssp_import import system_for_ssp

    stale = _with_ssd(exported, tmp_path / "stale.ssp", lambda ssd: re.sub(r'token="[^"]*"', 'token="other"', ssd))
    imported = system_for_ssp(stale)
    assert [c.kind for c in imported.components] == [None, None]
    assert sum("scalar-interface build" in w for w in imported.warnings) == 2
    assert any("list of log channels is not used" in w for w in imported.warnings)
    assert len(imported.connections) == 18                                 # q_ref[i] are scalar variables here
    theirs = read_log(run_scenario(imported, 0.5, tmp_path / "ssp.mcap").log_path).series["/robot/outputs"]
    system = resolve(load_scenario(ROOT / "scenarios" / "tripod_flat.toml"))
    ours = read_log(run_scenario(system, 0.5, tmp_path / "toml.mcap").log_path).series["/robot/joints"]
    np.testing.assert_array_equal(theirs.times_s, ours.times_s)
    scalar = np.stack([theirs[f"q[{i}]"] for i in range(18)], axis=1)
    np.testing.assert_array_equal(scalar, ours["q"])                       # same C code: the same numbers


@pytest.mark.slow
def test_a_partly_bound_array_is_refused_by_name(exported, tmp_path):
    from components.errors import ScenarioError
    from cosim.ssp_import import system_for_ssp

    def drop(ssd: str) -> str:
        start = ssd.index('<ssv:Parameter name="base_position_start[2]">')
        return ssd[:start] + ssd[ssd.index("</ssv:Parameter>", start) + len("</ssv:Parameter>"):]

    with pytest.raises(ScenarioError, match="robot: the parameters bind 2 of the 3 elements of base_position_start; "
                                            "this importer sets whole arrays"):
        system_for_ssp(_with_ssd(exported, tmp_path / "part.ssp", drop))


@pytest.mark.slow
def test_the_exported_ssd_and_its_parameter_sets_validate_against_the_ssp_schemas(exported):
    """Read back from the archive, independently of the export's own check: the SSD against the SSD schema and
    each inline parameter set (which that schema takes as any content) against the SSV schema."""
    from lxml import etree

    from cosim.ssp_import import NS, check_schema

    with zipfile.ZipFile(exported) as archive:
        root = check_schema(archive.read("SystemStructure.ssd"), "SystemStructureDescription.xsd", "the export")
    sets = root.findall(".//ssd:ParameterValues/ssv:ParameterSet", NS)
    assert len(sets) == 2
    for parameter_set in sets:
        check_schema(etree.tostring(parameter_set), "SystemStructureParameterValues.xsd", "an inline set")


@pytest.mark.slow
def test_a_scalar_interface_build_runs_bare_as_an_fmu_the_registry_does_not_know(exported, tmp_path):
    """Its model identifier is the registry's 'cpg', its variables are not (q_ref[0] ... q_ref[17]): it used to
    end in an internal error (KeyError) looking for the registry's channels."""
    from cosim.bare_fmu import scenario_for_fmu
    from cosim.log_reader import read_log
    from cosim.run import run_scenario

    with zipfile.ZipFile(exported) as archive:
        archive.extract("resources/cpg.fmu", tmp_path)
    system = resolve(scenario_for_fmu(tmp_path / "resources" / "cpg.fmu", stop_s=0.1))
    assert system.components[0].kind is None and "scalar-interface build" in system.warnings[0]
    log = read_log(run_scenario(system, log_path=tmp_path / "cpg.mcap").log_path)
    outputs = log.series["/cpg/outputs"]
    assert len(outputs.times_s) > 1 and outputs["q_ref[17]"].shape == outputs.times_s.shape
