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
from tests.helpers import ROOT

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
