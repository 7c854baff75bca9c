"""Export a scenario as an SSP 1.0 archive, and run one with an independent importer (the ecos engine).

The archive holds SystemStructure.ssd (components, connectors, connections, parameter bindings
inline), and the FMUs in resources/. Importers that do not read FMI 3.0 arrays get the FMUs built
with the scalar interface (`name[i]` for each array element; same C code), and every array
connection becomes one connection per element.
"""

from __future__ import annotations

import ctypes
import stat
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import replace
from pathlib import Path

import numpy as np

from components.errors import HexapodError
from cosim.files import partial_path, place, refuse_existing
from cosim.scenario import Connection, Endpoint
from cosim.ssp_import import (
    COMPONENT_ANNOTATION,
    EXPERIMENT_ANNOTATION,
    LOGGING_ANNOTATION,
    check_schema,
)
from cosim.ssp_import import SSC_NS as SSC
from cosim.ssp_import import SSD_NS as SSD
from cosim.ssp_import import SSV_NS as SSV
from cosim.system import ResolvedComponent, System

PARAMETER_SET = "scenario"
#: FMI 3.0 type -> the SSP 1.0 connector and parameter type that holds it (SSP 1.0's Integer is 32-bit)
_SSC_TYPES = {"Float64": "Real", "Float32": "Real", "Int32": "Integer", "Int16": "Integer", "Int8": "Integer",
              "UInt16": "Integer", "UInt8": "Integer", "Boolean": "Boolean", "String": "String",
              "Enumeration": "Enumeration", "Binary": "Binary"}


def _ssc_type(component: str, info: object) -> str:
    """The SSP 1.0 type of a variable; HexapodError naming it if SSP 1.0 has none that holds its values."""
    if info.type not in _SSC_TYPES:
        raise HexapodError(f"export-ssp: {component}.{info.name} is {info.type}; this export writes the SSP 1.0 "
                           "types Real, Integer (32-bit), Boolean, String, Enumeration and Binary only")
    return _SSC_TYPES[info.type]


def scalar_fmu(component: ResolvedComponent) -> Path:
    """The component's FMU with the scalar interface (built and cached under fmus/scalar/)."""
    from components.fmi3.build import build_fmu, fmu_directory

    entry = component.entry()
    if entry is None:
        return component.fmu_path                  # a foreign FMU goes in as it is
    spec = entry.spec()
    return build_fmu(replace(spec, scalar_interface=True), out_dir=fmu_directory() / "scalar").path


def _elements(connection: Connection, system: System) -> list[tuple[str, str]]:
    """(source connector, target connector) pairs of the scalar interface: one per array element."""
    source, target = connection.source, connection.target

    def scalar(endpoint: Endpoint, index: int) -> str:
        count = system.component(endpoint.component).variables[endpoint.variable].count
        return f"{endpoint.variable}[{index}]" if count > 1 else endpoint.variable

    if source.index is None and target.index is None:
        count = system.component(source.component).variables[source.variable].count
        return [(scalar(source, i), scalar(target, i)) for i in range(count)]
    return [(scalar(source, source.index or 0), scalar(target, target.index or 0))]


def _scalar_values(component: ResolvedComponent) -> list[tuple[str, object, object]]:
    """(scalar name, its VariableRef, value) for every start value of the component."""
    values = []
    for name, value in component.start_values.items():
        info = component.variables[name]
        if isinstance(value, list):
            values += [(f"{name}[{i}]", info, v) for i, v in enumerate(value)]
        else:
            values.append((name, info, value))
    return values


def _format(value: object, ssc_type: str, info: object) -> str:
    if ssc_type == "Boolean":
        return "true" if value else "false"
    if ssc_type in ("String", "Binary"):            # a Binary is given as hexadecimal digits, as xs:hexBinary
        return str(value)
    if ssc_type == "Enumeration":                   # SSV takes the item's name
        return value if isinstance(value, str) else next(n for n, v in info.items.items() if v == value)
    return str(int(value)) if ssc_type == "Integer" else repr(float(value))


def _enumeration_name(component: str, info: object) -> str:
    """The name under which the SSD's Enumerations list a variable's items (one per variable: the importer's
    VariableRef keeps the items, not the FMU's type name)."""
    return f"{component}.{info.name}"


def _connector_type(connector: ET.Element, component: str, info: object, enumerations: dict) -> None:
    ssc_type = _ssc_type(component, info)
    attributes = {"unit": info.unit} if info.unit and ssc_type == "Real" else {}
    if ssc_type == "Enumeration":
        attributes = {"name": _enumeration_name(component, info)}
        enumerations[attributes["name"]] = info.items
    ET.SubElement(connector, f"{{{SSC}}}{ssc_type}", attributes)


def ssd_xml(system: System) -> str:
    """SystemStructure.ssd for the system (FMUs referenced as resources/<component>.fmu)."""
    for prefix, uri in (("ssd", SSD), ("ssc", SSC), ("ssv", SSV)):
        ET.register_namespace(prefix, uri)
    scenario = system.scenario
    root = ET.Element(f"{{{SSD}}}SystemStructureDescription", {"version": "1.0", "name": scenario.name})
    ssd_system = ET.SubElement(root, f"{{{SSD}}}System", {"name": scenario.name,
                                                           "description": scenario.description})
    elements = ET.SubElement(ssd_system, f"{{{SSD}}}Elements")
    pairs = {i: _elements(c, system) for i, c in enumerate(system.connections)}
    enumerations: dict[str, dict[str, int]] = {}
    for component in system.components:
        element = ET.SubElement(elements, f"{{{SSD}}}Component", {
            "name": component.name, "source": f"resources/{component.name}.fmu",
            "type": "application/x-fmu-sharedlibrary"})
        connectors = ET.SubElement(element, f"{{{SSD}}}Connectors")
        used = set()
        for i, connection in enumerate(system.connections):
            for source_name, target_name in pairs[i]:
                if connection.source.component == component.name:
                    used.add((source_name, "output", connection.source.variable))
                if connection.target.component == component.name:
                    used.add((target_name, "input", connection.target.variable))
        for name, kind, variable in sorted(used):
            connector = ET.SubElement(connectors, f"{{{SSD}}}Connector", {"name": name, "kind": kind})
            _connector_type(connector, component.name, component.variables[variable], enumerations)
        bindings = ET.SubElement(element, f"{{{SSD}}}ParameterBindings")
        if component.kind is not None:        # the importer's way back to the array FMU (cosim/ssp_import.py)
            annotation = ET.SubElement(ET.SubElement(element, f"{{{SSD}}}Annotations"), f"{{{SSC}}}Annotation",
                                       {"type": COMPONENT_ANNOTATION})
            ET.SubElement(annotation, "Component", {"registry": component.kind, "token": component.token})
        values = ET.SubElement(ET.SubElement(bindings, f"{{{SSD}}}ParameterBinding"), f"{{{SSD}}}ParameterValues")
        parameter_set = ET.SubElement(values, f"{{{SSV}}}ParameterSet", {"version": "1.0", "name": PARAMETER_SET})
        parameters = ET.SubElement(parameter_set, f"{{{SSV}}}Parameters")
        for name, info, value in _scalar_values(component):
            ssc_type = _ssc_type(component.name, info)
            parameter = ET.SubElement(parameters, f"{{{SSV}}}Parameter", {"name": name})
            ET.SubElement(parameter, f"{{{SSV}}}{ssc_type}", {"value": _format(value, ssc_type, info)})
    connections = ET.SubElement(ssd_system, f"{{{SSD}}}Connections")
    for i, connection in enumerate(system.connections):
        for source_name, target_name in pairs[i]:
            ET.SubElement(connections, f"{{{SSD}}}Connection", {
                "startElement": connection.source.component, "startConnector": source_name,
                "endElement": connection.target.component, "endConnector": target_name})
    if enumerations:
        listed = ET.SubElement(root, f"{{{SSD}}}Enumerations")
        for name, items in enumerations.items():
            enumeration = ET.SubElement(listed, f"{{{SSC}}}Enumeration", {"name": name})
            for item, number in items.items():
                ET.SubElement(enumeration, f"{{{SSC}}}Item", {"name": item, "value": str(number)})
    experiment = ET.SubElement(root, f"{{{SSD}}}DefaultExperiment", {
        "startTime": repr(scenario.experiment.start_s), "stopTime": repr(scenario.experiment.stop_s)})
    annotations = ET.SubElement(experiment, f"{{{SSD}}}Annotations")
    annotation = ET.SubElement(annotations, f"{{{SSC}}}Annotation", {"type": EXPERIMENT_ANNOTATION})
    ET.SubElement(annotation, "Experiment", {"stepSize": repr(scenario.experiment.step_s),
                                             "algorithm": scenario.experiment.algorithm,
                                             "maxStepHalvings": str(scenario.experiment.max_step_halvings),
                                             "seed": str(scenario.seed)})
    logging = scenario.logging
    annotation = ET.SubElement(annotations, f"{{{SSC}}}Annotation", {"type": LOGGING_ANNOTATION})
    node = ET.SubElement(annotation, "Logging", {
        "decimation": str(logging.decimation), "transformsDecimation": str(logging.transforms_decimation),
        "compression": logging.compression, "channels": "all" if logging.channels is None else "listed"})
    for channel in logging.channels or ():
        ET.SubElement(node, "Channel", {"name": channel})
    ET.indent(root)
    text = '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
    check_schema(text.encode(), "SystemStructureDescription.xsd", f"the SSD written for {scenario.name}")
    for parameter_set in root.iter(f"{{{SSV}}}ParameterSet"):     # the SSD's schema takes them as any content
        check_schema(ET.tostring(parameter_set), "SystemStructureParameterValues.xsd",
                     f"a parameter set written for {scenario.name}")
    return text


def export_ssp(system: System, out: Path, overwrite: bool = False) -> Path:
    """Write the SSP archive `out` (.ssp); an existing `out` only if `overwrite` (cosim/files.py)."""
    refuse_existing(out, "the SSP archive", overwrite)
    fmus = {component.name: scalar_fmu(component) for component in system.components}
    partial = partial_path(out)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as archive:
            archive.writestr("SystemStructure.ssd", ssd_xml(system))
            for name, path in fmus.items():
                archive.write(path, f"resources/{name}.fmu")
    except OSError as error:
        partial.unlink(missing_ok=True)
        raise HexapodError(f"{out}: the SSP archive cannot be written ({error.strerror})") from None
    place(partial, out, "the SSP archive", overwrite)
    return out


# ---------------------------------------------------------------------------- the ecos engine


def _prepare_ecos() -> None:
    """ecospy needs libtbb (from the tbb wheel) loaded and its helper binaries executable."""
    import sys

    library = Path(sys.prefix) / "lib" / "libtbb.so.12"
    if not library.is_file():
        raise HexapodError(f"the ecos engine needs {library} (pip install tbb)")
    ctypes.CDLL(str(library), mode=ctypes.RTLD_GLOBAL)
    import importlib.util

    spec = importlib.util.find_spec("ecospy")
    if spec is None or spec.origin is None:
        raise HexapodError("the ecos engine is not installed (pip install ecospy)")
    for binary in (Path(spec.origin).parent / "binaries").glob("*"):
        if binary.suffix not in (".exe", ".dll"):
            binary.chmod(binary.stat().st_mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)


def run_in_ecos(ssp_path: Path, step_s: float, n_steps: int, probes: list[str]) -> np.ndarray:
    """Run the SSP in ecos for n_steps; `probes` ('component::variable') after every step, (n_steps, len)."""
    _prepare_ecos()
    from ecospy import EcosSimulation

    simulation = EcosSimulation(step_size=step_s, ssp_path=str(ssp_path))
    try:
        simulation.init(parameter_set=PARAMETER_SET)
        rows = []
        for _ in range(n_steps):
            simulation.step(1)
            rows.append([simulation.get_real(p) for p in probes])
    finally:
        simulation.terminate()
        simulation.free()
    return np.array(rows)
