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
    assert by_name["gait"].type == "Int32" and by_name["gait"].max == "2"
    assert {u.variable.name for u in description.outputs} == {"x", "y", "q_ref", "duty_factor", "hip_phase_error",
                                                             "limb_phase_error", "in_transition"}


