"""SSP import (`hexapod run SYSTEM.ssp`, cosim/ssp_import.py) on SSPs another tool wrote (pyssp-standard, a
library for writing SSP files) and on SSPs written by hand to the SSP 1.0 schema in OMSimulator's layout (FMUs as
resources/0001_<name>.fmu, system-level SSV files with `Element.variable` names and a prefix, inline sets on a
component, units, its FixedStepMaster annotation for the step). The FMUs are tests/fmus/all_types, whose outputs are
closed forms of their parameters and inputs (all_types.c), so each expected value below follows from the FMU's
equations, not from our master."""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pytest

from components.errors import ScenarioError
from cosim.log_reader import read_log
from cosim.run import run_scenario
from cosim.ssp_import import check_schema, scenario_for_ssp, system_for_ssp
from tests.fmus import all_types

HEADER = ('<?xml version="1.0" encoding="UTF-8"?>\n'
          '<ssd:SystemStructureDescription xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
          'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
          'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
          'xmlns:oms="https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd" '
          'name="{name}" version="1.0" generationTool="written by hand to the SSP 1.0 schema">\n')

#: OMSimulator's layout. "Source 1" is not an identifier; its p_f64 is bound inline (4.25) and again by the system
#: (8.5, which wins: higher levels take precedence); B's p_i32 is bound by two system-level SSVs (the later wins).
OMS_SSD = HEADER + """
  <ssd:System name="root" description="two all_types FMUs, one feeding the other">
    <ssd:ParameterBindings>
      <ssd:ParameterBinding source="resources/root.ssv"/>
      <ssd:ParameterBinding source="resources/b.ssv" prefix="B."/>
    </ssd:ParameterBindings>
    <ssd:Elements>
      <ssd:Component name="Source 1" type="application/x-fmu-sharedlibrary" source="resources/0001_all_types.fmu">
        <ssd:Connectors>
          <ssd:Connector name="y_i32" kind="output"><ssc:Integer/></ssd:Connector>
          <ssd:Connector name="y_str" kind="output"><ssc:String/></ssd:Connector>
          <ssd:Connector name="y_bin" kind="output"><ssc:Binary/></ssd:Connector>
          <ssd:Connector name="y_enum" kind="output"><ssc:Enumeration name="Colour"/></ssd:Connector>
          <ssd:Connector name="y_arr[2]" kind="output"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="event_time" kind="parameter"><ssc:Real unit="ms_as_s"/></ssd:Connector>
        </ssd:Connectors>
        <ssd:ParameterBindings>
          <ssd:ParameterBinding>
            <ssd:ParameterValues>
              <ssv:ParameterSet version="1.0" name="inline">
                <ssv:Parameters>
                  <ssv:Parameter name="p_f64"><ssv:Real value="4.25"/></ssv:Parameter>
                  <ssv:Parameter name="n"><ssv:Integer value="5"/></ssv:Parameter>
                  <ssv:Parameter name="p_str"><ssv:String value="from the SSD"/></ssv:Parameter>
                  <ssv:Parameter name="p_bin"><ssv:Binary value="DEADBEEF"/></ssv:Parameter>
                  <ssv:Parameter name="p_enum"><ssv:Enumeration value="Blue"/></ssv:Parameter>
                  <ssv:Parameter name="event_time"><ssv:Real value="0.05" unit="s"/></ssv:Parameter>
                  <ssv:Parameter name="not_a_variable"><ssv:Real value="1"/></ssv:Parameter>
                </ssv:Parameters>
              </ssv:ParameterSet>
            </ssd:ParameterValues>
          </ssd:ParameterBinding>
        </ssd:ParameterBindings>
      </ssd:Component>
      <ssd:Component name="B" type="application/x-fmu-sharedlibrary" source="resources/0002_all_types.fmu">
        <ssd:Connectors>
          <ssd:Connector name="u_f64" kind="input"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="u_i32" kind="input"><ssc:Integer/></ssd:Connector>
          <ssd:Connector name="u_str" kind="input"><ssc:String/></ssd:Connector>
        </ssd:Connectors>
      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="Source 1" startConnector="y_arr[2]" endElement="B" endConnector="u_f64"/>
      <ssd:Connection startElement="B" startConnector="u_i32" endElement="Source 1" endConnector="y_i32"/>
      <ssd:Connection startElement="Source 1" startConnector="y_str" endElement="B" endConnector="u_str"/>
      <ssd:Connection startElement="Source 1" startConnector="y_bin" endElement="B" endConnector="u_bin"/>
      <ssd:Connection startElement="Source 1" startConnector="y_enum" endElement="B" endConnector="u_enum"/>
    </ssd:Connections>
    <ssd:Annotations>
      <ssc:Annotation type="org.openmodelica">
        <oms:Annotations><oms:SimulationInformation><oms:FixedStepMaster description="oms-ma" stepSize="0.02"/>
        </oms:SimulationInformation></oms:Annotations>
      </ssc:Annotation>
    </ssd:Annotations>
  </ssd:System>
  <ssd:Units>
    <ssc:Unit name="ms_as_s"><ssc:BaseUnit s="1"/></ssc:Unit>
  </ssd:Units>
  <ssd:DefaultExperiment startTime="0" stopTime="0.2"/>
</ssd:SystemStructureDescription>
"""

SSV = """<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="{name}">
  <ssv:Parameters>
{parameters}
  </ssv:Parameters>
</ssv:ParameterSet>
"""


def _parameters(**values: tuple[str, str]) -> str:
    return "\n".join(f'    <ssv:Parameter name="{name}"><ssv:{kind} value="{value}"/></ssv:Parameter>'
                     for name, (kind, value) in values.items())


ROOT_SSV = SSV.format(name="root", parameters=_parameters(**{"Source 1.p_f64": ("Real", "8.5"),
                                                             "B.p_i32": ("Integer", "7"),
                                                             "Nobody.p_f64": ("Real", "1")}))
B_SSV = SSV.format(name="b", parameters=_parameters(p_i32=("Integer", "1000"), p_f64=("Real", "0.5")))


@pytest.fixture(scope="module")
def all_types_fmu(tmp_path_factory) -> Path:
    return all_types.build(tmp_path_factory.mktemp("all_types"))


def _archive(path: Path, ssd: str, fmu: Path, files: dict[str, str] | None = None,
             fmus: tuple[str, ...] = ("resources/0001_all_types.fmu", "resources/0002_all_types.fmu")) -> Path:
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("SystemStructure.ssd", ssd)
        for name in fmus:
            archive.write(fmu, name)
        for name, text in (files or {}).items():
            archive.writestr(name, text)
    return path


@pytest.fixture
def oms_ssp(all_types_fmu, tmp_path) -> Path:
    return _archive(tmp_path / "two echoes.ssp", OMS_SSD.format(name="two echoes"), all_types_fmu,
                    {"resources/root.ssv": ROOT_SSV, "resources/b.ssv": B_SSV})


def test_an_omsimulator_style_ssp_runs_as_its_fmus_equations_say(oms_ssp, tmp_path):
    system = system_for_ssp(oms_ssp)
    experiment = system.scenario.experiment
    assert (experiment.start_s, experiment.stop_s, experiment.step_s) == (0.0, 0.2, 0.02)   # OMSimulator's step
    warnings = "\n".join(system.warnings)
    assert "'not_a_variable' matches no variable" in warnings and "'Nobody.p_f64' names no component" in warnings
    assert "'Source 1' is 'Source_1' here" in warnings
    log = read_log(run_scenario(system, log_path=tmp_path / "run.mcap").log_path)
    a, b = log.series["/Source_1/outputs"], log.series["/B/outputs"]
    t, k = a.times_s, np.arange(len(a.times_s))
    np.testing.assert_allclose(t, 0.02 * k, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(a["y_f64"], 8.5 * a.times_s)           # the system's p_f64 over the component's
    assert a["y_arr"].shape == (11, 5)                                    # n = 5 from the inline set
    np.testing.assert_array_equal(a["y_arr"][:, 2], 2 * a.times_s)
    np.testing.assert_array_equal(b["y_f64"][1:], 0.5 * b.times_s[1:] + a["y_arr"][1:, 2])   # B.p_f64 from b.ssv
    # B.p_i32: root.ssv says 7, the later b.ssv 1000; Source 1's y_i32 = p_i32 (its start) + 0 + k
    np.testing.assert_array_equal(b["y_i32"][1:], 1000 + a["y_i32"][1:] + k[1:])
    assert list(b["echo_str"][1:]) == [f"from the SSD {i}" for i in k[1:]] == list(a["y_str"][1:])
    assert bytes(a["y_bin"][0])[:4] == bytes.fromhex("DEADBEEF") and list(b["echo_bin"][1:]) == list(a["y_bin"][1:])
    assert list(b["echo_enum"][1:]) == list(a["y_enum"][1:]) and a["y_enum"][0] == 3       # p_enum = Blue = 3
    # event_time = 0.05 s (the FMU's own is 0.1234 s): crossed in the step from 0.04 to 0.06 s, once
    assert list(a["y_event"]) == [0, 0, 0] + [1] * 8


def test_an_unpacked_folder_and_a_bare_ssd_run_the_same(oms_ssp, tmp_path):
    folder = tmp_path / "unpacked"
    with zipfile.ZipFile(oms_ssp) as archive:
        archive.extractall(folder)
    archive_run = read_log(run_scenario(system_for_ssp(oms_ssp), log_path=tmp_path / "a.mcap").log_path)
    for source in (folder, folder / "SystemStructure.ssd"):
        other = read_log(run_scenario(system_for_ssp(source), log_path=tmp_path / f"{source.name}.mcap").log_path)
        for topic in ("/Source_1/outputs", "/B/outputs"):
            for name in ("y_f64", "y_i32", "echo_str"):
                assert list(other.series[topic][name]) == list(archive_run.series[topic][name]), (source, topic, name)


def test_the_step_comes_from_the_fmus_without_an_annotation_and_from_the_command_line(oms_ssp, all_types_fmu,
                                                                                        tmp_path):
    plain = OMS_SSD.format(name="plain").replace('<oms:FixedStepMaster description="oms-ma" stepSize="0.02"/>', "")
    path = _archive(tmp_path / "plain.ssp", plain, all_types_fmu, {"resources/root.ssv": ROOT_SSV,
                                                                    "resources/b.ssv": B_SSV})
    assert scenario_for_ssp(path)[0].experiment.step_s == 0.01          # all_types' DefaultExperiment stepSize
    scenario = scenario_for_ssp(oms_ssp, step_s=0.05, stop_s=0.12)[0]
    assert (scenario.experiment.step_s, scenario.experiment.stop_s) == (0.05, pytest.approx(0.15))  # up to the grid


def _broken(ssd: str, old: str, new: str) -> str:
    assert old in ssd, old
    return ssd.replace(old, new, 1)


BASE = OMS_SSD.format(name="broken")
SOURCE_1 = ('<ssd:Component name="Source 1" type="application/x-fmu-sharedlibrary" '
            'source="resources/0001_all_types.fmu">')
FIRST_CONNECTION = ('<ssd:Connection startElement="Source 1" startConnector="y_arr[2]" endElement="B" '
                    'endConnector="u_f64"/>')
Y_STR = '<ssd:Connector name="y_str" kind="output"><ssc:String/></ssd:Connector>'
CASES = {
    "schema": (_broken(BASE, '<ssd:Component name="B" ', '<ssd:Component '),
               "does not validate against the SSP 1.0 schema (SystemStructureDescription.xsd): line"),
    "nested system": (_broken(BASE, "</ssd:Elements>", '<ssd:System name="inner"/></ssd:Elements>'),
                      "nested systems (ssd:System inside ssd:Elements) (inner): not supported"),
    "signal dictionary": (_broken(BASE, "</ssd:Elements>", '<ssd:SignalDictionaryReference name="bus" '
                                                           'dictionary="d"/></ssd:Elements>'), "signal dictionaries"),
    "parameter mapping": (_broken(BASE, '<ssd:ParameterBinding source="resources/b.ssv" prefix="B."/>',
                                  '<ssd:ParameterBinding source="resources/b.ssv" prefix="B."><ssd:ParameterMapping '
                                  'source="m.ssm"/></ssd:ParameterBinding>'), "parameter mappings"),
    "transformation": (_broken(BASE, FIRST_CONNECTION, FIRST_CONNECTION[:-2] + '><ssc:LinearTransformation '
                                                                               'factor="2"/></ssd:Connection>'),
                       "transformations on connections (LinearTransformation)"),
    "system connector": (_broken(BASE, FIRST_CONNECTION, '<ssd:Connection startConnector="outside" endElement="B" '
                                                         'endConnector="u_f64"/>'), "system connectors are not"),
    "model exchange": (_broken(BASE, SOURCE_1, SOURCE_1[:-1] + ' implementation="ModelExchange">'),
                       "component Source 1 asks for the ModelExchange interface"),
    "referenced ssd": (_broken(BASE, SOURCE_1, SOURCE_1.replace("application/x-fmu-sharedlibrary",
                                                                "application/x-ssp-definition")),
                       "component Source 1 is a referenced SSD (a nested system)"),
    "two outputs": (_broken(BASE, 'endElement="B" endConnector="u_str"', 'endElement="B" endConnector="y_str"'),
                    "Source 1.y_str -> B.y_str joins output and output"),
    "connector type": (_broken(BASE, '<ssd:Connector name="y_str" kind="output"><ssc:String/>',
                               '<ssd:Connector name="y_str" kind="output"><ssc:Real/>'),
                       "connector Source 1.y_str is Real, but the FMU's y_str is String"),
    "connector unit": (_broken(BASE, 'kind="parameter"><ssc:Real unit="ms_as_s"/>',
                               'kind="parameter"><ssc:Real unit="ms"/>'),
                       "connector Source 1.event_time is in ms, the FMU's event_time in s; this importer converts "
                       "no units"),
    "connector kind": (_broken(BASE, '<ssd:Connector name="y_i32" kind="output">',
                               '<ssd:Connector name="y_i32" kind="input">'),
                       "connector Source 1.y_i32 is of kind input, but the FMU's y_i32 is output"),
    "unknown connector": (_broken(BASE, '<ssd:Connector name="y_str" kind="output">',
                                  '<ssd:Connector name="y_strr" kind="output">'),
                          "Source 1 has no variable 'y_strr' (did you mean y_str"),
    "parameter type": (_broken(BASE, '<ssv:String value="from the SSD"/>', '<ssv:Real value="1"/>'),
                       "parameter Source 1.p_str is Real, but the FMU's p_str is String"),
    "an output bound": (_broken(BASE, '<ssv:Parameter name="n"><ssv:Integer value="5"/></ssv:Parameter>',
                                 '<ssv:Parameter name="u_f64"><ssv:Real value="1"/></ssv:Parameter>'
                                 '<ssv:Parameter name="y_arr[0]"><ssv:Real value="1"/></ssv:Parameter>'),
                         "y_arr is an output; this importer sets parameters and inputs"),
    "duplicate names": (_broken(BASE, '<ssd:Component name="B" ', '<ssd:Component name="Source 1" '),
                        "two components are named 'Source 1'"),
    "parameter connection": (_broken(BASE, '<ssd:Connector name="event_time" kind="parameter">',
                                     '<ssd:Connector name="event_time" kind="parameter">') .replace(
        FIRST_CONNECTION, '<ssd:Connection startElement="Source 1" startConnector="event_time" endElement="B" '
                          'endConnector="p_f64"/>').replace(
        '<ssd:Connector name="u_f64" kind="input">', '<ssd:Connector name="p_f64" kind="calculatedParameter">'),
        "connector B.p_f64 is of kind calculatedParameter, but the FMU's p_f64 is parameter"),
    "inline set": (_broken(BASE, '<ssv:String value="from the SSD"/>', '<ssv:Boolean value="True"/>'),
                   "an inline ssv:ParameterSet: does not validate against the SSP 1.0 schema"),
    "annotation number": (_broken(BASE, 'stepSize="0.02"', 'stepSize="1 ms"'),
                          "OMSimulator's FixedStepMaster stepSize = '1 ms' is not a number"),
    "element past the end": (_broken(BASE, FIRST_CONNECTION, FIRST_CONNECTION.replace("y_arr[2]", "y_arr[5]")),
                             "connection end Source 1.y_arr[5]: Source 1 has no variable 'y_arr[5]'"),
    "scaled connector unit": (_broken(BASE, 'kind="parameter"><ssc:Real unit="ms_as_s"/>',
                                      'kind="parameter"><ssc:Real unit="ms"/>').replace(
        "</ssd:Units>", '<ssc:Unit name="ms"><ssc:BaseUnit s="1" factor="0.001"/></ssc:Unit></ssd:Units>'),
        "connector Source 1.event_time is in ms, the FMU's event_time in s"),
    "parameter unit": (_broken(BASE, '<ssv:Real value="0.05" unit="s"/>', '<ssv:Real value="50" unit="ms"/>').replace(
        "</ssd:Units>", '<ssc:Unit name="ms"><ssc:BaseUnit s="1" factor="0.001"/></ssc:Unit></ssd:Units>'),
        "parameter Source 1.event_time is in ms, the FMU's event_time in s; this importer converts no units"),
    "two connectors of a name": (_broken(BASE, Y_STR, Y_STR + Y_STR.replace("String", "Real")),
                                 "component Source 1 has two connectors named 'y_str'"),
    "missing fmu": (_broken(BASE, "resources/0001_all_types.fmu", "resources/nothing.fmu"),
                    "'resources/nothing.fmu' is not in the archive"),
    "web uri": (_broken(BASE, "resources/0001_all_types.fmu", "https://example.org/a.fmu"),
                "only relative and file: URIs are supported, not https:"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_what_the_importer_cannot_do_is_named(case, all_types_fmu, tmp_path):
    ssd, message = CASES[case]
    path = _archive(tmp_path / "broken.ssp", ssd, all_types_fmu, {"resources/root.ssv": ROOT_SSV,
                                                                   "resources/b.ssv": B_SSV})
    with pytest.raises(ScenarioError) as raised:
        system_for_ssp(path)
    assert message in str(raised.value)


def test_an_invalid_ssv_file_is_named(all_types_fmu, tmp_path):
    path = _archive(tmp_path / "bad.ssp", BASE, all_types_fmu, {"resources/root.ssv": ROOT_SSV,
                                                                 "resources/b.ssv": B_SSV.replace(' name="b"', "")})
    with pytest.raises(ScenarioError, match=r"resources/b.ssv\): does not validate against the SSP 1.0 schema "
                                            r"\(SystemStructureParameterValues.xsd\)"):
        system_for_ssp(path)
    scenario, warnings = scenario_for_ssp(path, validate=False)          # --no-validate reads it anyway
    assert any("--no-validate" in w for w in warnings) and scenario.components[1].name == "B"


def test_not_an_archive_is_one_clear_line(tmp_path):
    path = tmp_path / "x.ssp"
    path.write_text("not a zip")
    with pytest.raises(ScenarioError, match="is not an SSP archive"):
        scenario_for_ssp(path)


def test_the_schema_check_itself_rejects_what_the_schema_forbids():
    """Independent of the importer: the check refuses an SSD without its required System element."""
    from components.errors import HexapodError

    empty = HEADER.format(name="x") + "</ssd:SystemStructureDescription>\n"
    with pytest.raises(HexapodError, match="does not validate"):
        check_schema(empty.encode(), "SystemStructureDescription.xsd", "x.ssd")


def test_run_an_ssp_as_a_user_types_it(oms_ssp, all_types_fmu, tmp_path):
    from tests.helpers import hexapod

    done = hexapod("run", str(oms_ssp), "--out", str(tmp_path / "run.mcap"))
    assert done.returncode == 0, done.stderr
    assert "matches no variable" in done.stderr
    broken = _archive(tmp_path / "broken.ssp", CASES["nested system"][0], all_types_fmu)
    failed = hexapod("run", str(broken), "--no-log")
    assert failed.returncode == 1 and "nested systems" in failed.stderr and "Traceback" not in failed.stderr


OMS_STEP = """<ssd:Annotations><ssc:Annotation type="org.openmodelica"><oms:Annotations><oms:SimulationInformation>
<oms:FixedStepMaster description="oms-ma" stepSize="0.02"/></oms:SimulationInformation></oms:Annotations>
</ssc:Annotation></ssd:Annotations>"""

TWO_TOML = """
[experiment]
stop = 0.2
step = 0.01

[components.a]
fmu = "{fmu}"

[components.a.parameters]
p_enum = "Blue"
p_bin = "0badcafe"
p_str = "exported"
p_i32 = -7
p_bool = true
p_f64 = 1.25

[components.b]
fmu = "{fmu}"

[components.b.inputs]
u_shade = "Dark"

[logging]
decimation = 1

[[connections]]
from = "a.y_enum"
to = "b.u_enum"

[[connections]]
from = "a.y_bin"
to = "b.u_bin"

[[connections]]
from = "a.y_arr[2]"
to = "b.u_f64"

[[connections]]
from = "a.y_str"
to = "b.u_str"
"""


def test_an_export_of_foreign_fmus_with_enumerations_and_binaries_round_trips(all_types_fmu, tmp_path):
    """export-ssp writes Enumeration and Binary connectors and parameters (and the SSD's Enumerations); the import
    gives the scenario's log back, every message."""
    from cosim.scenario import parse_scenario
    from cosim.ssp import export_ssp
    from cosim.system import resolve
    from tests.helpers import log_messages

    scenario_path = tmp_path / "two.toml"
    scenario_path.write_text(TWO_TOML.format(fmu=all_types_fmu))
    system = resolve(parse_scenario(scenario_path.read_text(), str(scenario_path)))
    archive = export_ssp(system, tmp_path / "two.ssp")
    with zipfile.ZipFile(archive) as opened:
        ssd = opened.read("SystemStructure.ssd").decode()
    assert '<ssc:Enumeration name="a.y_enum"' in ssd and '<ssv:Enumeration value="Blue"' in ssd
    assert '<ssv:Binary value="0badcafe"' in ssd and "<ssc:Binary" in ssd
    imported = system_for_ssp(archive)
    assert scenario_for_ssp(archive, step_s=0.05)[0].experiment.step_s == 0.05     # --step over our annotation
    both = tmp_path / "both.ssp"
    with zipfile.ZipFile(archive) as opened, zipfile.ZipFile(both, "w") as target:
        for name in opened.namelist():
            data = opened.read(name)
            if name == "SystemStructure.ssd":
                data = data.decode().replace("</ssd:System>", OMS_STEP + "</ssd:System>").replace(
                    "<ssd:SystemStructureDescription ", '<ssd:SystemStructureDescription xmlns:oms="urn:oms" ').encode()
            target.writestr(name, data)
    assert scenario_for_ssp(both)[0].experiment.step_s == 0.01      # our annotation (0.01) over OMSimulator's 0.02
    ours = run_scenario(system, log_path=tmp_path / "toml.mcap").log_path
    theirs = run_scenario(imported, log_path=tmp_path / "ssp.mcap").log_path
    a, b = log_messages(theirs), log_messages(ours)
    assert sorted(a) == sorted(b) == ["/a/outputs", "/b/outputs"]
    for topic in b:
        assert a[topic] == b[topic], topic


NO_VALIDATE_CASES = {
    "no system": (lambda ssd: ssd[:ssd.index("<ssd:System ")] + ssd[ssd.index("</ssd:System>") + 13:],
                  "the SSD has no ssd:System"),
    "no connector": (lambda ssd: ssd.replace('startConnector="y_str" ', ""),
                     "an ssd:Connection has no startConnector attribute"),
    "no source": (lambda ssd: ssd.replace('source="resources/0002_all_types.fmu"', ""),
                  "an ssd:Component has no source attribute"),
    "bad start": (lambda ssd: ssd.replace('startTime="0"', 'startTime="abc"'), "startTime = 'abc' is not a number"),
    "inline real": (lambda ssd: ssd.replace('<ssv:Real value="4.25"/>', '<ssv:Real value="abc"/>'),
                    "parameter p_f64 = 'abc' is not a number"),
    "inline kind": (lambda ssd: ssd.replace('<ssv:Real value="4.25"/>', '<ssv:Float value="1"/>'),
                    "the parameter 'p_f64' has no value of an SSP 1.0 type"),
}


@pytest.mark.parametrize("case", list(NO_VALIDATE_CASES))
def test_without_the_schema_check_a_broken_ssd_is_still_one_clear_error(case, all_types_fmu, tmp_path):
    edit, message = NO_VALIDATE_CASES[case]
    path = _archive(tmp_path / "broken.ssp", edit(BASE), all_types_fmu, {"resources/root.ssv": ROOT_SSV,
                                                                         "resources/b.ssv": B_SSV})
    with pytest.raises(ScenarioError) as raised:
        scenario_for_ssp(path, validate=False)
    assert message in str(raised.value)


def test_a_damaged_member_and_a_read_only_cache_are_named(oms_ssp, tmp_path, monkeypatch):
    damaged = tmp_path / "damaged.ssp"
    data = bytearray(oms_ssp.read_bytes())
    with zipfile.ZipFile(oms_ssp) as archive:
        info = archive.getinfo("resources/0001_all_types.fmu")
    start = info.header_offset + 30 + len(info.filename) + len(info.extra) + 100
    data[start:start + 64] = bytes(64)                        # inside the stored FMU: its CRC no longer matches
    damaged.write_bytes(bytes(data))
    with pytest.raises(ScenarioError, match="'resources/0001_all_types.fmu' is damaged in the archive"):
        scenario_for_ssp(damaged)
    not_a_folder = tmp_path / "file"
    not_a_folder.write_text("")
    monkeypatch.setenv("HEXAPOD_FMU_DIR", str(not_a_folder))
    with pytest.raises(ScenarioError, match="cannot be unpacked into .*; set HEXAPOD_FMU_DIR to a writable folder"):
        scenario_for_ssp(oms_ssp)


def test_fmus_beside_the_archive_and_by_file_uri(all_types_fmu, tmp_path):
    beside = tmp_path / "all_types.fmu"
    beside.write_bytes(all_types_fmu.read_bytes())
    ssd = (BASE.replace('source="resources/0001_all_types.fmu"', 'source="../all_types.fmu"')
           .replace('source="resources/0002_all_types.fmu"', f'source="file://{beside}"')
           .replace('<ssd:ParameterBinding source="resources/b.ssv"',
                    '<ssd:ParameterBinding source="file:resources/b.ssv"'))          # a relative file: URI
    path = _archive(tmp_path / "beside.ssp", ssd, all_types_fmu, {"resources/root.ssv": ROOT_SSV,
                                                                  "resources/b.ssv": B_SSV}, fmus=())
    scenario = scenario_for_ssp(path)[0]
    assert [c.fmu for c in scenario.components] == [str(beside.resolve()), str(beside)]


def test_the_log_records_the_scenario_the_ssp_amounts_to(oms_ssp, tmp_path):
    from cosim.scenario import parse_scenario

    system = system_for_ssp(oms_ssp)
    log = read_log(run_scenario(system, log_path=tmp_path / "run.mcap").log_path)
    text = log.metadata["scenario"]["text"]
    assert text == system.scenario.text and "[components.Source_1.parameters]" in text
    again = parse_scenario(text, "again.toml")
    assert again.components == system.scenario.components and again.connections == system.scenario.connections


def test_text_beyond_the_basic_plane_and_a_step_that_does_not_fit(oms_ssp, all_types_fmu, tmp_path):
    ssd = (BASE.replace('<ssv:String value="from the SSD"/>', '<ssv:String value="smile \U0001f600 back\\slash"/>')
           .replace('stepSize="0.02"', 'stepSize="0.03"'))
    path = _archive(tmp_path / "odd.ssp", ssd, all_types_fmu, {"resources/root.ssv": ROOT_SSV,
                                                               "resources/b.ssv": B_SSV})
    scenario, warnings = scenario_for_ssp(path)
    assert scenario.components[0].parameters["p_str"] == "smile \U0001f600 back\\slash"
    assert scenario.experiment.step_s == pytest.approx(0.2 / 7)              # 0.03 shortened to fit 0.2 s
    assert any("the step 0.03 s does not divide the run" in w for w in warnings)
    kept = scenario_for_ssp(path, stop_s=0.2)[0]                             # --stop-time: the step is kept
    assert kept.experiment.step_s == 0.03 and kept.experiment.stop_s == pytest.approx(0.21)
    stepped, warnings = scenario_for_ssp(path, step_s=0.03)                  # --step: kept, the stop moves, said
    assert stepped.experiment.stop_s == pytest.approx(0.21)
    assert any("the stop time 0.2 s is off the 0.03 s step's grid; the run stops at 0.21 s" in w for w in warnings)


def test_a_scaled_unit_on_a_variable_without_one_is_a_warning(all_types_fmu, tmp_path):
    ssd = (BASE.replace('<ssd:Connector name="u_f64" kind="input"><ssc:Real/>',
                        '<ssd:Connector name="u_f64" kind="input"><ssc:Real unit="mm"/>')
           .replace("</ssd:Units>", '<ssc:Unit name="mm"><ssc:BaseUnit m="1" factor="0.001"/></ssc:Unit></ssd:Units>'))
    path = _archive(tmp_path / "mm.ssp", ssd, all_types_fmu, {"resources/root.ssv": ROOT_SSV,
                                                              "resources/b.ssv": B_SSV})
    warnings = scenario_for_ssp(path)[1]
    assert any("connector B.u_f64 is in mm, which the SSD scales from SI, but the FMU's variable has no unit" in w
               for w in warnings)


def test_an_ssp_written_by_pyssp_standard_runs(all_types_fmu, tmp_path):
    """pyssp-standard (another project's SSP writer) writes the SSD and an SSV; the run follows the FMU's equations
    with the SSV's values."""
    from pyssp_standard.common_content_ssc import TypeInteger, TypeReal
    from pyssp_standard.ssd import Component, Connection, Connector, DefaultExperiment, ParameterBinding, System
    from pyssp_standard.ssp import SSP
    from pyssp_standard.ssv import SSV

    target = tmp_path / "made.ssp"
    with SSP(target, mode="w") as ssp:
        ssp.add_resource(all_types_fmu)
        with SSV(ssp.unpacked_path / "resources" / "values.ssv", mode="w") as ssv:
            ssv.version, ssv.name = "1.0", "values"
            ssv.add_parameter("A.event_time", "Real", value=0.045, unit="s")   # its Real needs a unit
            ssv.add_parameter("B.p_i32", "Integer", value=1000)
        with ssp.system_structure as ssd:
            ssd.name, ssd.version = "made_by_pyssp", "1.0"
            system = System(name="root")
            for name, connectors in (("A", [("y_f64", "output", TypeReal(None)), ("y_i32", "output", TypeInteger())]),
                                     ("B", [("u_f64", "input", TypeReal(None)), ("u_i32", "input", TypeInteger())])):
                component = Component()
                component.name, component.source = name, "resources/all_types.fmu"
                component.component_type = "application/x-fmu-sharedlibrary"
                component.connectors = [Connector(name=n, kind=k, type_=t) for n, k, t in connectors]
                system.elements.append(component)
            system.connections = [Connection(start_element="A", start_connector=c, end_element="B",
                                             end_connector=c.replace("y_", "u_")) for c in ("y_f64", "y_i32")]
            system.parameter_bindings = [ParameterBinding(source="resources/values.ssv")]
            ssd.system = system
            experiment = DefaultExperiment()
            experiment.start_time, experiment.stop_time = 0.0, 0.2
            ssd.default_experiment = experiment
    with zipfile.ZipFile(target) as archive:
        assert 'generationTool="pyssp_standard"' in archive.read("SystemStructure.ssd").decode()
    system = system_for_ssp(target)
    assert system.scenario.experiment.step_s == 0.01                     # all_types' default step: SSP 1.0 has none
    log = read_log(run_scenario(system, log_path=tmp_path / "run.mcap").log_path)
    a, b = log.series["/A/outputs"], log.series["/B/outputs"]
    k = np.arange(len(a.times_s))
    assert list(a["y_event"][:7]) == [0, 0, 0, 0, 0, 1, 1]                   # event_time 0.045 s (its own: 0.1234)
    np.testing.assert_array_equal(b["y_f64"][1:], 2.5 * b.times_s[1:] + a["y_f64"][1:])    # p_f64 its start
    np.testing.assert_array_equal(b["y_i32"][1:], 1000 + a["y_i32"][1:] + k[1:])


def test_element_connections_merge_only_when_they_carry_a_whole_array_in_order():
    from types import SimpleNamespace

    from cosim.ssp_import import _merged

    def element(name: str, count: int) -> SimpleNamespace:
        return SimpleNamespace(config_name=name, variables={"y": SimpleNamespace(count=count),
                                                            "u": SimpleNamespace(count=count)})

    a, b = element("a", 2), element("b", 2)
    assert _merged([(a, "y", 0, b, "u", 0), (a, "y", 1, b, "u", 1)]) == [("a.y", "b.u")]
    assert _merged([(a, "y", 0, b, "u", 1), (a, "y", 1, b, "u", 0)]) == [("a.y[0]", "b.u[1]"), ("a.y[1]", "b.u[0]")]
    assert _merged([(a, "y", 0, b, "u", 0)]) == [("a.y[0]", "b.u[0]")]
