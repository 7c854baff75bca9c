"""Run an SSP 1.0 system: `hexapod run SYSTEM.ssp` turns the archive's SystemStructure.ssd into the scenario it
describes and runs that, as `hexapod run MODEL.fmu` does for one FMU.

What is read (every SSD and SSV checked against the SSP 1.0 schemas FMPy ships, fmpy/ssp/schema):

- components with FMU sources (`application/x-fmu-sharedlibrary`; in the archive, beside it, or `file:` URIs);
- their connectors (kind, type and unit checked against the FMU's variables; `name[i]` is element i of an FMU
  array `name`, or the scalar variable of that name in a scalarised FMU);
- connections (the flow runs from the output to the input whichever end SSP calls start; the element
  connections of a whole array become one array connection);
- parameter bindings, inline or in SSV files, with their prefix, on components and on the system (names
  `Element.variable`); later bindings win at one level and the system's win over a component's, as the SSP 1.0
  schema's ParameterBinding documentation says; names that match no variable are ignored there, and here with a
  warning;
- units: a connector's or parameter's unit must be the FMU variable's (by name, or by the same SI base units,
  factor and offset in the SSD's and the FMU's unit definitions); no conversion is made;
- the default experiment (start 0 and stop start + 1 s where it gives none, as for a bare FMU).

SSP 1.0 has no step size. It is taken from `--step`, else this project's annotation (`org.hexapod-cosim.
experiment`, written by `hexapod export-ssp`), else OMSimulator's (`FixedStepMaster stepSize`), else the smallest
default step of the FMUs, else FMPy's `auto_interval` of the run.

Refused with an error that names the feature: nested systems, referenced SSDs, signal dictionaries, parameter
mappings, connections to the system's own connectors, transformations on connections, parameter connections,
Model Exchange components, other component types.

A component that `hexapod export-ssp` wrote from a registry component (annotation `org.hexapod-cosim.component`)
runs as that registry component when its instantiation token is the one this checkout builds: the same C code
with the array interface, so the log has the scenario's channels and the round trip is exact. Otherwise the FMU
in the archive runs as it is.
"""

from __future__ import annotations

import functools
import hashlib
import math
import os
import posixpath
import re
import tempfile
import urllib.parse
import zipfile
import zlib
from dataclasses import dataclass, field, replace
from pathlib import Path

from lxml import etree

from components.errors import HexapodError, ImporterError, ScenarioError
from components.fmi3.importer import VariableRef, read_description, variable_refs
from components.registry import COMPONENTS, component
from cosim.bare_fmu import fit_to_grid, fmu_default_step
from cosim.scenario import Scenario, parse_scenario
from cosim.system import System, article, resolve, unknown_variable

SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
NS = {"ssd": SSD_NS, "ssc": SSC_NS, "ssv": SSV_NS}
FMU_TYPE = "application/x-fmu-sharedlibrary"
PARAMETER_SET_TYPE = "application/x-ssp-parameter-set"
#: annotation types this project writes (cosim/ssp.py) and reads
EXPERIMENT_ANNOTATION = "org.hexapod-cosim.experiment"
LOGGING_ANNOTATION = "org.hexapod-cosim.logging"
COMPONENT_ANNOTATION = "org.hexapod-cosim.component"
#: SSP 1.0 value and connector types -> the FMI 3.0 types they hold
SSP_TYPES = {"Real": ("Float64", "Float32"), "Integer": ("Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32",
                                                          "Int64", "UInt64"),
             "Boolean": ("Boolean",), "String": ("String",), "Enumeration": ("Enumeration",), "Binary": ("Binary",)}
_ELEMENT = re.compile(r"^(.*)\[([0-9]+)\]$")
#: Largest SSD or SSV read (a judgement bound: tripod_flat's exported SSD is 13 kB)
MAX_XML_BYTES = 64 * 2**20
#: Largest FMU unpacked from an archive (the robot's is 0.4 MB)
MAX_FMU_BYTES = 2**31


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _number(text: str | None, kind: type, what: str, where: str) -> float | int:
    """`text` as a finite float or an int; ScenarioError naming `what` otherwise."""
    try:
        value = kind(text.strip()) if kind is int else float(text)
    except (TypeError, ValueError, AttributeError):
        raise ScenarioError(where, "", f"{what} = {text!r} is not {'an integer' if kind is int else 'a number'}") \
            from None
    if kind is float and not math.isfinite(value):
        raise ScenarioError(where, "", f"{what} = {text!r} must be finite")
    return value


def _required(node: etree._Element, attribute: str, where: str) -> str:
    value = node.get(attribute)
    if value is None:
        raise ScenarioError(where, "", f"an ssd:{etree.QName(node).localname} has no {attribute} attribute")
    return value


def _schema_dir() -> Path:
    import fmpy.ssp

    return Path(fmpy.ssp.__file__).parent / "schema"


@functools.cache
def _schema(name: str) -> etree.XMLSchema:
    return etree.XMLSchema(file=str(_schema_dir() / name))


def check_schema(xml: bytes, schema: str, where: str) -> etree._Element:
    """`xml` parsed and validated against the SSP 1.0 schema file `schema` (e.g. SystemStructureDescription.xsd);
    HexapodError naming `where` and the first problems otherwise."""
    root = parse_xml(xml, where)
    checker = _schema(schema)
    if not checker.validate(root):
        problems = "; ".join(f"line {e.line}: {e.message}" for e in list(checker.error_log)[:3])
        raise HexapodError(f"{where} does not validate against the SSP 1.0 schema ({schema}): {problems}")
    return root


def parse_xml(xml: bytes, where: str) -> etree._Element:
    try:
        return etree.fromstring(xml, etree.XMLParser(resolve_entities=False, no_network=True, huge_tree=False))
    except etree.XMLSyntaxError as error:
        raise HexapodError(f"{where} is not well-formed XML: {error}") from None


# ---------------------------------------------------------------------------------------- the container


class _Container:
    """Where the SSD and the URIs in it resolve: an .ssp archive, an unpacked SSP folder, or a bare .ssd file."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.archive: zipfile.ZipFile | None = None
        if path.is_dir():
            self.base, self.ssd_name = path, "SystemStructure.ssd"
        elif path.suffix.lower() == ".ssd":
            self.base, self.ssd_name = path.parent, path.name
        else:
            try:
                self.archive = zipfile.ZipFile(path)
            except (zipfile.BadZipFile, OSError) as error:
                raise self.error(f"is not an SSP archive (a zip file): {error}") from None
            self.base, self.ssd_name = path, "SystemStructure.ssd"     # the archive stands for its root folder

    def error(self, message: str) -> ScenarioError:
        return ScenarioError(str(self.path), "", message)

    def close(self) -> None:
        if self.archive is not None:
            self.archive.close()

    def _member(self, uri: str) -> str | Path:
        """The archive member or file a relative URI of the SSD names (relative to the SSD; a file: URI's path
        too if it is relative)."""
        parts = urllib.parse.urlsplit(uri)
        if parts.scheme not in ("", "file") or parts.netloc not in ("", "localhost"):
            raise self.error(f"'{uri}': only relative and file: URIs are supported, not {parts.scheme}:")
        name = urllib.parse.unquote(parts.path)
        if not name:
            raise self.error(f"'{uri}' names no file")
        if name.startswith("/"):
            return Path(name)
        normal = posixpath.normpath(name)
        if self.archive is not None and not normal.startswith("../"):
            return normal
        return Path(os.path.normpath(self.base / normal)).resolve()

    def read(self, uri: str, limit: int = MAX_XML_BYTES) -> bytes:
        """The bytes of what `uri` names: an archive member or a regular file, at most `limit` bytes."""
        where = self._member(uri)
        try:
            if isinstance(where, str):
                size = self.archive.getinfo(where).file_size
                if size > limit:
                    raise self.error(f"'{uri}' unpacks to {size} bytes; at most {limit} are read")
                return self.archive.read(where)
            if not where.is_file():
                raise self.error(f"'{uri}' ({where}) is not a regular file" if where.exists() else
                                 f"'{uri}' ({where}) does not exist")
            if where.stat().st_size > limit:
                raise self.error(f"'{uri}' ({where}) has more than {limit} bytes")
            return where.read_bytes()
        except KeyError:
            raise self.error(f"'{uri}' is not in the archive") from None
        except (zipfile.BadZipFile, zlib.error, EOFError) as error:
            raise self.error(f"'{uri}' is damaged in the archive ({error})") from None
        except OSError as error:
            raise self.error(f"'{uri}' ({where}) cannot be read: {error.strerror}") from None

    def fmu(self, uri: str) -> Path:
        """A path to the FMU `uri` names: a file beside the SSP, or one extracted from the archive into a cache
        keyed by its content (fmus/ssp/<sha256>/)."""
        where = self._member(uri)
        if isinstance(where, Path):
            if not where.is_file():
                raise self.error(f"the FMU '{uri}' ({where}) does not exist")
            return where
        data = self.read(uri, MAX_FMU_BYTES)
        from components.fmi3.build import fmu_directory

        folder = fmu_directory() / "ssp" / hashlib.sha256(data).hexdigest()[:20]
        target = folder / posixpath.basename(where)
        if target.is_file():
            return target
        try:
            folder.mkdir(parents=True, exist_ok=True)
            with tempfile.NamedTemporaryFile(dir=folder, suffix=".partial", delete=False) as partial:
                partial.write(data)
            os.chmod(partial.name, 0o644 & ~_umask())
            os.replace(partial.name, target)         # atomic: a concurrent import sees the whole file or none
        except OSError as error:
            raise self.error(f"the FMU '{uri}' cannot be unpacked into {folder} ({error.strerror}); set "
                             "HEXAPOD_FMU_DIR to a writable folder") from None
        return target


# ---------------------------------------------------------------------------------------- reading the SSD


@dataclass(frozen=True)
class Connector:
    name: str
    kind: str                     #: input, output, parameter, calculatedParameter, inout
    type: str | None              #: Real, Integer, Boolean, String, Enumeration, Binary (None: not given)
    unit: str | None


@dataclass(frozen=True)
class ParameterValue:
    type: str                     #: the SSV type: Real, Integer, Boolean, String, Enumeration, Binary
    value: object                 #: float, int, bool or str (an item name; hexadecimal digits for Binary)
    unit: str | None
    where: str                    #: the SSD or SSV it came from


@dataclass
class Element:
    """One SSD component, as read."""

    name: str                                  #: the SSD's name
    config_name: str                           #: an identifier for the scenario
    fmu: str                                   #: what the scenario names: an FMU path, or a registry component
    fmu_path: Path                             #: the FMU file itself
    connectors: dict[str, Connector]
    values: dict[str, ParameterValue] = field(default_factory=dict)
    variables: dict[str, VariableRef] = field(default_factory=dict)
    units: dict[str, tuple] = field(default_factory=dict)      #: the FMU's unit definitions (see _units)
    description: object = None                                 #: the FMU's model description (fmpy)


def _refuse_unsupported(system: etree._Element, where: str) -> None:
    checks = ((".//ssd:Elements/ssd:System", "nested systems (ssd:System inside ssd:Elements)"),
              (".//ssd:Elements/ssd:SignalDictionaryReference", "signal dictionaries (SignalDictionaryReference)"),
              (".//ssd:SignalDictionaries", "signal dictionaries (ssd:SignalDictionaries)"),
              (".//ssd:ParameterMapping", "parameter mappings (ssd:ParameterMapping, SSM)"),
              (".//ssd:Connection/ssc:LinearTransformation", "transformations on connections (LinearTransformation)"),
              (".//ssd:Connection/ssc:BooleanMappingTransformation", "transformations on connections"),
              (".//ssd:Connection/ssc:IntegerMappingTransformation", "transformations on connections"),
              (".//ssd:Connection/ssc:EnumerationMappingTransformation", "transformations on connections"))
    for path, feature in checks:
        found = system.find(path, NS)
        if found is not None:
            name = found.get("name")
            raise ScenarioError(where, "", f"{feature}{f' ({name})' if name else ''}: not supported by this "
                                           "importer; flatten the system into one level of FMU components")
    for connection in system.findall("ssd:Connections/ssd:Connection", NS):
        if connection.get("startElement") is None or connection.get("endElement") is None:
            raise ScenarioError(where, "", f"the connection {_describe(connection)} joins a connector of the system "
                                           "itself: system connectors are not supported (connect components directly)")


def _describe(connection: etree._Element) -> str:
    start = ".".join(filter(None, (connection.get("startElement"), connection.get("startConnector"))))
    end = ".".join(filter(None, (connection.get("endElement"), connection.get("endConnector"))))
    return f"{start} -> {end}"


def _connectors(element: etree._Element, where: str) -> dict[str, Connector]:
    connectors: dict[str, Connector] = {}
    for c in element.findall("ssd:Connectors/ssd:Connector", NS):
        if c.get("name") in connectors:
            raise ScenarioError(where, "", f"component {element.get('name')} has two connectors named "
                                           f"'{c.get('name')}'")
        typed = next((t for t in c if isinstance(t.tag, str) and t.tag.startswith(f"{{{SSC_NS}}}")), None)
        kind = etree.QName(typed).localname if typed is not None else None
        connectors[c.get("name")] = Connector(c.get("name"), c.get("kind"), kind,
                                              typed.get("unit") if typed is not None else None)
    return connectors


def _units(root: etree._Element, where: str) -> dict[str, tuple]:
    """name -> (kg, m, s, A, K, mol, cd, rad, factor, offset) from an ssc:Units block."""
    units = {}
    for unit in root.findall("ssd:Units/ssc:Unit", NS) + root.findall("ssv:Units/ssc:Unit", NS):
        base = unit.find("ssc:BaseUnit", NS)
        name = unit.get("name")
        if base is None or name is None:
            continue                        # the schema requires both; without --no-validate this cannot happen
        what = f"unit {name}"
        units[name] = tuple(_number(base.get(k, "0"), int, f"{what} {k}", where)
                            for k in ("kg", "m", "s", "A", "K", "mol", "cd", "rad")) \
            + (_number(base.get("factor", "1"), float, f"{what} factor", where),
               _number(base.get("offset", "0"), float, f"{what} offset", where))
    return units


def _fmu_units(description: object) -> dict[str, tuple]:
    units = {}
    for unit in description.unitDefinitions or []:
        base = unit.baseUnit
        if base is not None:
            units[unit.name] = tuple(int(getattr(base, k, 0) or 0) for k in ("kg", "m", "s", "A", "K", "mol", "cd",
                                                                               "rad")) \
                + (float(base.factor or 1.0), float(base.offset or 0.0))
    return units


def _same_unit(given: str | None, declared: str | None, ssp_units: dict, fmu_units: dict) -> bool:
    if given is None or declared is None or given == declared:
        return True
    return given in ssp_units and declared in fmu_units and ssp_units[given] == fmu_units[declared]


def _unitless_note(what: str, given: str | None, declared: str | None, ssp_units: dict) -> str | None:
    """A warning when a value comes in a scaled unit (factor or offset in the SSD) to a variable without one."""
    if given is None or declared is not None or given not in ssp_units or ssp_units[given][8:] == (1.0, 0.0):
        return None
    return f"{what} is in {given}, which the SSD scales from SI, but the FMU's variable has no unit: the value is " \
           "used as it is"


def _parameter_set(root: etree._Element, where: str, prefix: str) -> tuple[dict[str, ParameterValue], dict]:
    values = {}
    for parameter in root.findall("ssv:Parameters/ssv:Parameter", NS):
        name = parameter.get("name")
        typed = next((t for t in parameter if isinstance(t.tag, str) and t.tag.startswith(f"{{{SSV_NS}}}")), None)
        kind = etree.QName(typed).localname if typed is not None else None
        if name is None or kind not in SSP_TYPES:
            raise ScenarioError(where, "", f"the parameter {name!r} has no value of an SSP 1.0 type (ssv:Real, "
                                           "ssv:Integer, ssv:Boolean, ssv:String, ssv:Enumeration, ssv:Binary)")
        text, what = typed.get("value"), f"parameter {name}"
        if text is None:
            raise ScenarioError(where, "", f"{what} has no value")
        if kind in ("Real", "Integer"):
            value: object = _number(text, float if kind == "Real" else int, what, where)
        elif kind == "Boolean":
            if text.strip() not in ("true", "false", "1", "0"):
                raise ScenarioError(where, "", f"{what} = {text!r} is not an xs:boolean (true, false, 1, 0)")
            value = text.strip() in ("true", "1")
        else:                          # String, Enumeration (an item name), Binary (hexadecimal digits)
            value = text.strip() if kind == "Binary" else text
        values[prefix + name] = ParameterValue(kind, value, typed.get("unit"), where)
    return values, _units(root, where)


def _bindings(element: etree._Element, container: _Container, validate: bool, units: dict) -> dict[str,
                                                                                                   ParameterValue]:
    """The values of an element's parameter bindings in order (later ones win)."""
    values: dict[str, ParameterValue] = {}
    where = f"{container.path} ({container.ssd_name})"
    for binding in element.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
        kind = binding.get("type", PARAMETER_SET_TYPE)
        if kind != PARAMETER_SET_TYPE:
            raise ScenarioError(where, "", f"parameter binding of type {kind}: only {PARAMETER_SET_TYPE} (SSV) is "
                                           "supported")
        if binding.get("sourceBase", "SSD") != "SSD":
            raise ScenarioError(where, "", "parameter binding with sourceBase='component' is not supported (give "
                                           "the SSV's location relative to the SSD)")
        prefix, source = binding.get("prefix", ""), binding.get("source")
        if source is not None:
            label = f"{container.path} ({source})"
            root = _checked(container.read(source), "SystemStructureParameterValues.xsd", label, validate)
            found, found_units = _parameter_set(root, label, prefix)
        else:
            inline = binding.find("ssd:ParameterValues/ssv:ParameterSet", NS)
            if inline is not None and validate:     # the SSD's schema takes it as any content (lax): check it here
                _checked(etree.tostring(inline), "SystemStructureParameterValues.xsd",
                         f"{where}: an inline ssv:ParameterSet", True)
            found, found_units = _parameter_set(inline, where, prefix) if inline is not None else ({}, {})
        units.update(found_units)
        values.update(found)
    return values


def _checked(xml: bytes, schema: str, label: str, validate: bool) -> etree._Element:
    """The parsed file, checked against its schema unless `validate` is false; ScenarioError naming it."""
    try:
        return check_schema(xml, schema, label) if validate else parse_xml(xml, label)
    except HexapodError as error:
        hint = "; if it is known to run despite this, add --no-validate" if validate else ""
        raise ScenarioError(label, "", f"{error}{hint}".removeprefix(f"{label} ")) from None


def _annotation(element: etree._Element, kind: str, child: str) -> etree._Element | None:
    """The first `child` element (any namespace) of an annotation of type `kind` under `element`."""
    for annotation in element.findall("ssd:Annotations/ssc:Annotation", NS):
        if annotation.get("type") == kind:
            for node in annotation.iter():
                if isinstance(node.tag, str) and etree.QName(node).localname == child:
                    return node
    return None


def _omsimulator_step(root: etree._Element, where: str) -> float | None:
    """OMSimulator's step: a FixedStepMaster in one of its annotations (type org.openmodelica), anywhere."""
    for annotation in root.iter(f"{{{SSC_NS}}}Annotation"):
        if annotation.get("type") != "org.openmodelica":
            continue
        for node in annotation.iter():
            if isinstance(node.tag, str) and etree.QName(node).localname == "FixedStepMaster" \
                    and node.get("stepSize") is not None:
                return _number(node.get("stepSize"), float, "OMSimulator's FixedStepMaster stepSize", where)
    return None


def _identifier(name: str, taken: set[str]) -> str:
    """An identifier for a scenario component from an SSD element name."""
    text = re.sub(r"\W", "_", name.encode("ascii", "replace").decode().replace("?", "_"))
    text = text if text and not text[0].isdigit() else f"c_{text}"
    candidate, n = text, 2
    while candidate in taken:
        candidate, n = f"{text}_{n}", n + 1
    return candidate


def _registry_component(element: etree._Element) -> tuple[str, Path] | None:
    """The registry component an element was exported from and its FMU, if this checkout builds the same FMU."""
    node = _annotation(element, COMPONENT_ANNOTATION, "Component")
    if node is None or node.get("registry") not in COMPONENTS:
        return None
    built = component(node.get("registry")).build()
    return (node.get("registry"), built.path) if built.token == node.get("token") else None


# ---------------------------------------------------------------------------------------- variables


def _variable(element: Element, name: str) -> tuple[str, int | None] | None:
    """(variable, element index or None) that an SSP name (connector or parameter) stands for."""
    if name in element.variables:
        return name, None
    match = _ELEMENT.match(name)
    if match and match.group(1) in element.variables and element.variables[match.group(1)].is_array:
        index = int(match.group(2))
        return (match.group(1), index) if index < element.variables[match.group(1)].count else None
    return None


#: SSP connector kind -> the FMI 3.0 causalities it may stand for
_KIND_CAUSALITIES = {"input": ("input",), "output": ("output",), "parameter": ("parameter", "structuralParameter"),
                     "calculatedParameter": ("calculatedParameter",)}


def _kind_fits(kind: str, causality: str) -> bool:
    return causality in _KIND_CAUSALITIES.get(kind, ())


def _check_connectors(element: Element, ssp_units: dict, where: str, warnings: list[str]) -> None:
    for connector in element.connectors.values():
        found = _variable(element, connector.name)
        if found is None:
            raise ScenarioError(where, "", f"connector {element.name}.{connector.name}: "
                                           f"{unknown_variable(element.name, connector.name, element.variables)}")
        info = element.variables[found[0]]
        if connector.kind == "inout" or not _kind_fits(connector.kind, info.causality):
            raise ScenarioError(where, "", f"connector {element.name}.{connector.name} is of kind {connector.kind}, "
                                           f"but the FMU's {info.name} is {info.causality}")
        if connector.type is not None and info.type not in SSP_TYPES[connector.type]:
            raise ScenarioError(where, "", f"connector {element.name}.{connector.name} is {connector.type}, but the "
                                           f"FMU's {info.name} is {info.type} (the SSP 1.0 schema: a type that "
                                           "differs from the FMU variable's is an error)")
        if not _same_unit(connector.unit, info.unit, ssp_units, element.units):
            raise ScenarioError(where, "", f"connector {element.name}.{connector.name} is in {connector.unit}, the "
                                           f"FMU's {info.name} in {info.unit}; this importer converts no units")
        note = _unitless_note(f"connector {element.name}.{connector.name}", connector.unit, info.unit, ssp_units)
        if note:
            warnings.append(f"{where}: {note}")


def _scenario_values(element: Element, ssp_units: dict, warnings: list[str]) -> tuple[dict, dict]:
    """(parameters, inputs) of the scenario from the element's bound values; arrays from their elements."""
    parameters: dict[str, object] = {}
    inputs: dict[str, object] = {}
    arrays: dict[str, dict[int, object]] = {}
    for name, bound in element.values.items():
        found = _variable(element, name)
        if found is None:
            warnings.append(f"{bound.where}: {element.name}: the parameter '{name}' matches no variable of the FMU "
                            "and is ignored (SSP 1.0's rule)")
            continue
        info = element.variables[found[0]]
        if info.type not in SSP_TYPES[bound.type]:
            raise ScenarioError(bound.where, "", f"parameter {element.name}.{name} is {bound.type}, but the FMU's "
                                                 f"{info.name} is {info.type}")
        if not _same_unit(bound.unit, info.unit, ssp_units, element.units):
            raise ScenarioError(bound.where, "", f"parameter {element.name}.{name} is in {bound.unit}, the FMU's "
                                                 f"{info.name} in {info.unit}; this importer converts no units")
        note = _unitless_note(f"parameter {element.name}.{name}", bound.unit, info.unit, ssp_units)
        if note:
            warnings.append(f"{bound.where}: {note}")
        if info.causality not in ("parameter", "structuralParameter", "input"):
            raise ScenarioError(bound.where, "", f"parameter {element.name}.{name}: the FMU's {info.name} is "
                                                 f"{article(info.causality)} {info.causality}; this importer sets "
                                                 "parameters and inputs")
        value = bound.value
        if found[1] is None:
            (inputs if info.causality == "input" else parameters)[info.name] = value
        else:
            arrays.setdefault(info.name, {})[found[1]] = value
    for name, elements in arrays.items():
        info = element.variables[name]
        where = next(b.where for n, b in element.values.items() if n.startswith(f"{name}["))
        if name in parameters or name in inputs:
            raise ScenarioError(where, "", f"{element.name}.{name} is bound both whole and by element")
        if sorted(elements) != list(range(info.count)):
            raise ScenarioError(where, "", f"{element.name}: the parameters bind {len(elements)} of the {info.count} "
                                           f"elements of {name}; this importer sets whole arrays (bind every element)")
        (inputs if info.causality == "input" else parameters)[name] = [elements[i] for i in range(info.count)]
    return parameters, inputs


def _read_variables(element: Element, validate: bool, where: str) -> None:
    """The FMU's variables, arrays sized by the structural parameters the SSP binds."""
    try:
        description = read_description(element.fmu_path, validate)
    except ImporterError as error:
        hint = ("; if it is known to run despite this, add --no-validate" if validate and "validate" in str(error)
                else "")
        raise ScenarioError(where, "", f"component {element.name}: {error}{hint}") from None
    if description.coSimulation is None:
        raise ScenarioError(where, "", f"component {element.name}: its FMU has no Co-Simulation interface; this "
                                       "master runs FMI 3.0 Co-Simulation FMUs")
    structural = {}
    for variable in description.modelVariables:
        bound = element.values.get(variable.name)
        if variable.causality == "structuralParameter" and bound is not None and isinstance(bound.value, int):
            structural[variable.name] = bound.value
    try:
        element.variables = variable_refs(description, structural)
    except ImporterError as error:
        raise ScenarioError(where, "", f"component {element.name}: {error}") from None
    element.units = _fmu_units(description)
    element.description = description


# ---------------------------------------------------------------------------------------- connections


def _endpoint(elements: dict[str, Element], name: str, connector: str, where: str) -> tuple[Element, str, int | None]:
    if name not in elements:
        raise ScenarioError(where, "", f"a connection names the element '{name}', which the system does not have")
    element = elements[name]
    found = _variable(element, connector)
    if found is None:
        raise ScenarioError(where, "", f"connection end {name}.{connector}: "
                                       f"{unknown_variable(name, connector, element.variables)}")
    return element, found[0], found[1]


def _kind(element: Element, connector: str, variable: str) -> str:
    declared = element.connectors.get(connector)
    if declared is not None:
        return declared.kind
    causality = element.variables[variable].causality
    return "parameter" if causality == "structuralParameter" else causality


def _connections(system: etree._Element, elements: dict[str, Element], where: str) -> list[tuple]:
    """(source element, variable, index, target element, variable, index) per SSD connection, output first."""
    flows = []
    for connection in system.findall("ssd:Connections/ssd:Connection", NS):
        start = _endpoint(elements, connection.get("startElement"), _required(connection, "startConnector", where),
                          where)
        end = _endpoint(elements, connection.get("endElement"), _required(connection, "endConnector", where), where)
        kinds = (_kind(start[0], connection.get("startConnector"), start[1]),
                 _kind(end[0], connection.get("endConnector"), end[1]))
        if kinds == ("output", "input"):
            flows.append(start + end)
        elif kinds == ("input", "output"):
            flows.append(end + start)
        elif set(kinds) == {"calculatedParameter", "parameter"}:
            raise ScenarioError(where, "", f"the connection {_describe(connection)} is a parameter connection "
                                           "(calculatedParameter -> parameter): not supported by this importer")
        else:
            raise ScenarioError(where, "", f"the connection {_describe(connection)} joins {kinds[0]} and {kinds[1]}; "
                                           "a connection joins an output and an input")
    return flows


def _merged(flows: list[tuple]) -> list[tuple[str, str]]:
    """Scenario connections ('a.x', 'b.y'): element connections that carry a whole array in order become one."""
    groups: dict[tuple, list[tuple]] = {}
    for flow in flows:
        groups.setdefault((flow[0].config_name, flow[1], flow[3].config_name, flow[4]), []).append(flow)
    out = []
    for (source, source_var, target, target_var), members in groups.items():
        count = members[0][0].variables[source_var].count
        whole = members[0][3].variables[target_var].count == count and len(members) == count and \
            sorted((m[2], m[5]) for m in members) == [(i, i) for i in range(count)]
        if whole and count > 1:
            out.append((f"{source}.{source_var}", f"{target}.{target_var}"))
            continue
        for flow in members:
            out.append((f"{source}.{source_var}" + (f"[{flow[2]}]" if flow[2] is not None else ""),
                        f"{target}.{target_var}" + (f"[{flow[5]}]" if flow[5] is not None else "")))
    return out


# ---------------------------------------------------------------------------------------- the experiment


def _experiment(root: etree._Element, elements: list[Element], step_s: float | None, stop_s: float | None,
                where: str, warnings: list[str]) -> dict[str, object]:
    default = root.find("ssd:DefaultExperiment", NS)
    given = {} if default is None else default.attrib
    start = _number(given["startTime"], float, "startTime", where) if "startTime" in given else 0.0
    stop = _number(given["stopTime"], float, "stopTime", where) if "stopTime" in given else start + 1.0
    stop = stop if stop_s is None else stop_s
    ours = _annotation(default, EXPERIMENT_ANNOTATION, "Experiment") if default is not None else None
    step = step_s
    if step is None and ours is not None and ours.get("stepSize") is not None:
        step = _number(ours.get("stepSize"), float, f"{EXPERIMENT_ANNOTATION} stepSize", where)
    if step is None:
        step = _omsimulator_step(root, where)
    if step is None:
        steps = [s for s in (fmu_default_step(e.description) for e in elements) if s is not None]
        step = min(steps) if steps else None
    if step is None:
        from fmpy.simulation import auto_interval

        step = float(auto_interval(stop - start))
    # both the SSP's: the step is shortened to fit the run; else, as for a scenario, the stop moves up to the grid
    fitted_stop, fitted_step = fit_to_grid(where, start, stop, step, keep_step=step_s is not None or stop_s is not None,
                                           keys=("stopTime / --stop-time", "step / --step"))
    if fitted_step != step:
        warnings.append(f"{where}: the step {step:g} s does not divide the run from {start:g} to {stop:g} s; "
                        f"it runs at {fitted_step:.10g} s (give --step to keep a step and move the stop instead)")
    elif stop_s is None and abs(fitted_stop - stop) > 1e-9 * step:     # --stop-time's move the run reports itself
        warnings.append(f"{where}: the stop time {stop:g} s is off the {step:g} s step's grid; the run stops at "
                        f"{fitted_stop:.10g} s")
    stop, step = fitted_stop, fitted_step
    experiment: dict[str, object] = {"start": start, "stop": stop, "step": step}
    if ours is not None:
        if ours.get("algorithm"):
            experiment["algorithm"] = ours.get("algorithm")
        if ours.get("maxStepHalvings"):
            experiment["max_step_halvings"] = _number(ours.get("maxStepHalvings"), int, "maxStepHalvings", where)
    return experiment


def _logging(root: etree._Element, where: str) -> dict[str, object]:
    default = root.find("ssd:DefaultExperiment", NS)
    ours = _annotation(default, LOGGING_ANNOTATION, "Logging") if default is not None else None
    if ours is None:
        return {"decimation": 1}
    logging: dict[str, object] = {}
    for attribute, key in (("decimation", "decimation"), ("transformsDecimation", "transforms_decimation")):
        if ours.get(attribute) is not None:
            logging[key] = _number(ours.get(attribute), int, f"{LOGGING_ANNOTATION} {attribute}", where)
    if ours.get("compression") is not None:
        logging["compression"] = ours.get("compression")
    if ours.get("channels") == "listed":
        logging["channels"] = [c.get("name") for c in ours
                               if isinstance(c.tag, str) and etree.QName(c).localname == "Channel"]
    return logging


# ---------------------------------------------------------------------------------------- the scenario


def _toml_string(text: str) -> str:
    """A TOML basic string: every character as it is but the quote, the backslash and the control characters,
    which are escaped (json.dumps would write a character beyond the BMP as surrogates, which TOML refuses)."""
    escaped = "".join(f"\\u{ord(c):04x}" if c in '"\\' or ord(c) < 0x20 or ord(c) == 0x7F else c for c in text)
    return f'"{escaped}"'


def _toml(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return _toml_string(value)
    return "[" + ", ".join(_toml(v) for v in value) + "]"


def _scenario_text(ssp_path: Path, name: str, description: str, seed: int, experiment: dict, logging: dict,
                   elements: list[Element], values: dict[str, tuple[dict, dict]], connections: list[tuple[str, str]],
                   validate: bool) -> str:
    lines = [f"# {ssp_path.name} (hexapod run SYSTEM.ssp): the scenario its SystemStructure.ssd describes",
             f"name = {_toml_string(name)}", f"description = {_toml_string(description)}", f"seed = {seed}", "",
             "[experiment]"]
    lines += [f"{key} = {_toml(value)}" for key, value in experiment.items()]
    for element in elements:
        parameters, inputs = values[element.config_name]
        lines += ["", f"[components.{element.config_name}]", f"fmu = {_toml_string(element.fmu)}"]
        if not validate:
            lines.append("validate = false")
        for section, table in (("parameters", parameters), ("inputs", inputs)):
            if table:
                lines += ["", f"[components.{element.config_name}.{section}]"]
                lines += [f"{_toml_string(key)} = {_toml(value)}" for key, value in table.items()]
    lines += ["", "[logging]"] + [f"{key} = {_toml(value)}" for key, value in logging.items()]
    for source, target in connections:
        lines += ["", "[[connections]]", f"from = {_toml_string(source)}", f"to = {_toml_string(target)}"]
    return "\n".join(lines) + "\n"


def _elements(system: etree._Element, container: _Container, validate: bool, ssp_units: dict,
              where: str) -> list[Element]:
    elements: list[Element] = []
    taken: set[str] = set()
    names: set[str] = set()
    for node in system.findall("ssd:Elements/ssd:Component", NS):
        name = _required(node, "name", where)
        if name in names:
            raise ScenarioError(where, "", f"two components are named '{name}'; a connection could not tell them "
                                           "apart")
        names.add(name)
        kind = node.get("type", FMU_TYPE)
        if kind != FMU_TYPE:
            what = "a referenced SSD (a nested system)" if "ssp" in kind else kind
            raise ScenarioError(where, "", f"component {name} is {what}: only FMU components ({FMU_TYPE}) are "
                                           "supported")
        if node.get("implementation", "any") not in ("any", "CoSimulation"):
            raise ScenarioError(where, "", f"component {name} asks for the {node.get('implementation')} interface; "
                                           "this master runs FMI 3.0 Co-Simulation FMUs")
        fmu = _registry_component(node)            # (what the scenario names, the FMU file)
        if fmu is None:
            path = container.fmu(_required(node, "source", where))
            fmu = (str(path), path)
        config_name = _identifier(name, taken)
        taken.add(config_name)
        element = Element(name, config_name, *fmu, _connectors(node, where))
        element.values = _bindings(node, container, validate, ssp_units)
        elements.append(element)
    if not elements:
        raise ScenarioError(where, "", "the system has no components")
    return elements


def _system_values(system: etree._Element, elements: list[Element], container: _Container, validate: bool,
                   ssp_units: dict, warnings: list[str]) -> None:
    """The system's own bindings (names `Element.variable`) over the components' (SSP: higher levels win)."""
    by_name = {e.name: e for e in elements}
    for name, bound in _bindings(system, container, validate, ssp_units).items():
        owner = next((e for e in sorted(by_name, key=len, reverse=True) if name.startswith(f"{e}.")), None)
        if owner is None:
            warnings.append(f"{bound.where}: the system parameter '{name}' names no component (Element.variable) "
                            "and is ignored (SSP 1.0's rule)")
            continue
        by_name[owner].values[name[len(owner) + 1:]] = bound


def system_for_ssp(ssp_path: Path, step_s: float | None = None, stop_s: float | None = None,
                   validate: bool = True) -> System:
    """The resolved system of an SSP, with the import's warnings before resolve's."""
    scenario, warnings = scenario_for_ssp(ssp_path, step_s, stop_s, validate)
    system = resolve(scenario)
    return replace(system, warnings=(*warnings, *system.warnings))


def scenario_for_ssp(ssp_path: Path, step_s: float | None = None, stop_s: float | None = None,
                     validate: bool = True) -> tuple[Scenario, list[str]]:
    """The scenario an SSP (archive, unpacked folder or .ssd file) describes, and warnings about what it ignores;
    `step_s` and `stop_s` override its experiment, `validate` false skips the schema checks (SSD, SSV, FMUs)."""
    where = str(ssp_path)
    if not ssp_path.exists():
        raise ScenarioError(where, "", "no such file")
    container = _Container(ssp_path)
    try:
        label = f"{ssp_path} ({container.ssd_name})"
        root = _checked(container.read(container.ssd_name), "SystemStructureDescription.xsd", label, validate)
        if etree.QName(root).localname != "SystemStructureDescription" or root.get("version") != "1.0":
            raise ScenarioError(where, "", f"SSD version {root.get('version')!r}: this importer reads SSP 1.0")
        system = root.find("ssd:System", NS)
        if system is None:
            raise ScenarioError(where, "", "the SSD has no ssd:System")
        _refuse_unsupported(system, where)
        warnings: list[str] = [] if validate else [f"{where}: --no-validate: its SSD and SSV files are read without "
                                                   "checking them against the SSP 1.0 schemas"]
        ssp_units = _units(root, where)
        elements = _elements(system, container, validate, ssp_units, where)
        _system_values(system, elements, container, validate, ssp_units, warnings)
    finally:
        container.close()
    for element in elements:
        _read_variables(element, validate, where)
        _check_connectors(element, ssp_units, where, warnings)
        if element.config_name != element.name:
            warnings.append(f"{where}: the component '{element.name}' is '{element.config_name}' here (scenario "
                            "component names are identifiers)")
    values = {e.config_name: _scenario_values(e, ssp_units, warnings) for e in elements}
    connections = _merged(_connections(system, {e.name: e for e in elements}, where))
    experiment = _experiment(root, elements, step_s, stop_s, where, warnings)
    ours = _annotation(root.find("ssd:DefaultExperiment", NS), EXPERIMENT_ANNOTATION, "Experiment") \
        if root.find("ssd:DefaultExperiment", NS) is not None else None
    seed = _number(ours.get("seed", "0"), int, "seed", where) if ours is not None else 0
    name = _identifier(ssp_path.stem, set())
    logging = _logging(root, where)
    if "channels" in logging and any(e.fmu not in COMPONENTS for e in elements):
        del logging["channels"]                  # named after the registry's channel groups, which this run lacks
        warnings.append(f"{where}: the export's list of log channels is not used: not every component runs as "
                        "its registry component; every channel is logged")
    text = _scenario_text(ssp_path, name, system.get("description") or root.get("name") or "", seed, experiment,
                          logging, elements, values, connections, validate)
    return parse_scenario(text, where), warnings
