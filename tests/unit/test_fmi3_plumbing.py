"""The shared FMI 3.0 plumbing: variable table, model description, build cache."""

from __future__ import annotations

from pathlib import Path

import pytest
from fmpy.model_description import read_model_description

from components.cpg import fmu as cpg_fmu
from components.fmi3.model_description import DefaultExperiment, model_description_xml
from components.fmi3.variables import Variable, number_variables


def test_variable_rules():
    with pytest.raises(ValueError, match="start value"):
        Variable("a", "Float64", "input", "continuous", "no start")
    with pytest.raises(ValueError, match="takes no start"):
        Variable("b", "Float64", "output", "continuous", "output with start", start=1.0)
    with pytest.raises(ValueError, match="unit"):
        Variable("c", "Float64", "parameter", "fixed", "bad unit", unit="furlong", start=1.0)
    with pytest.raises(ValueError, match="3 start values"):
        Variable("d", "Float64", "parameter", "fixed", "array", start=(1.0, 2.0), shape=(3,))
    with pytest.raises(ValueError, match="duplicate"):
        number_variables([Variable("e", "Int32", "input", "discrete", "", start=0)] * 2)


def test_model_description_roundtrip(tmp_path: Path):
    variables = number_variables(cpg_fmu.variables())
    xml = model_description_xml("cpg", "test", "{token}", variables, DefaultExperiment())
    (tmp_path / "modelDescription.xml").write_text(xml)
    description = read_model_description(str(tmp_path / "modelDescription.xml"), validate=True)
    by_name = {v.name: v for v in description.modelVariables}
    assert by_name["time"].causality == "independent"
    assert [int(d.start) for d in by_name["q_ref"].dimensions] == [18]
    assert by_name["phi_hk"].unit == "rad" and by_name["omega"].unit == "rad/s"
    assert by_name["gait"].type == "Int32" and by_name["gait"].max == "3"
    assert {u.variable.name for u in description.outputs} == {"x", "y", "q_ref", "signals", "duty_factor",
                                                             "hip_phase_error", "limb_phase_error", "in_transition"}




def test_an_archive_that_unpacks_too_large_or_too_many_is_refused(tmp_path, monkeypatch):
    """Issue 19 row 7: a compressed FMU that unpacked to 3 GiB was unpacked in full, per instance and worker."""
    import zipfile

    from components.errors import ImporterError
    from components.fmi3 import importer

    bomb = tmp_path / "bomb.fmu"
    with zipfile.ZipFile(bomb, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("binaries/x86_64-linux/big.so", b"\0" * 4_000_000)     # 4 MB of zeros: about 4 kB packed
        archive.writestr("modelDescription.xml", b"<fmiModelDescription/>")
    assert bomb.stat().st_size < 20_000
    importer.check_archive(bomb)                                                  # within the shipped bounds
    monkeypatch.setattr(importer, "MAX_FMU_UNPACKED_BYTES", 2**20)
    with pytest.raises(ImporterError, match="unpacks to 4 MiB in 2 files; an FMU may unpack to at most 1 MiB"):
        importer.check_archive(bomb)
    monkeypatch.setattr(importer, "MAX_FMU_UNPACKED_BYTES", 2**30)
    monkeypatch.setattr(importer, "MAX_FMU_FILES", 1)
    with pytest.raises(ImporterError, match="in 2 files"):
        importer.check_archive(bomb)
    not_zip = tmp_path / "not.fmu"
    not_zip.write_bytes(b"plain text")
    with pytest.raises(ImporterError, match="not a readable FMU archive"):
        importer.check_archive(not_zip)
