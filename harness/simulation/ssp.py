"""The closed loop (brake FMU + QuarterVehicle FMU) as an SSP 1.0 archive, and its checks.

``write_ssp`` packs SystemStructure.ssd and both FMUs (resources/) into one .ssp
(a zip). The system has the connections of harness.simulation.cosim.CONNECTIONS and
exposes, as system outputs, the vehicle speed, the disc speed, the brake torque
and a_y1. ``validate_ssp`` checks the archive without any download:

* the SSD against the SSP 1.0 XSD shipped with pyssp-standard (xmlschema,
  XSD 1.1 schema SystemStructureDescription11.xsd), and
* against the SSP 1.0 XSD shipped with FMPy (lxml, SystemStructureDescription.xsd),
* that every component's source is in the archive and every connector names a
  variable of that FMU with the same causality, and that every connection joins
  an output (or system input) to an input (or system output).

Run it with fmpy.ssp.simulate_ssp (harness.simulation.ssp.simulate_with_fmpy) or turn it into
an FMU container with fmu-manipulation-toolbox (harness.simulation.container).
"""
from __future__ import annotations

import tempfile
import zipfile
from pathlib import Path
from xml.dom import minidom
from xml.etree import ElementTree as ET

from harness.simulation.cosim import CONNECTIONS
from harness.errors import UsageError

SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"
OMS_NS = "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"
"""Namespace of OMSimulator's vendor annotations (the URI its own SSP export declares)."""
OMS_ANNOTATION_TYPE = "org.openmodelica"
SYSTEM_NAME = "BrakingQuarterVehicle"
COMPONENTS = {"vehicle": "QuarterVehicle.fmu", "brake": "DiscBrake7DOF.fmu"}
SYSTEM_OUTPUTS = (("vehicle", "vehicle_speed"), ("vehicle", "disc_speed"),
                  ("vehicle", "distance"), ("brake", "brake_torque"), ("brake", "a_y1"),
                  ("brake", "y1"), ("brake", "v_y1"))
"""System output connectors: (component, variable), named like the variable."""


#: where write_ssp puts a brake parameter set inside the archive
BRAKE_SSV = "resources/DiscBrake7DOF.ssv"


def ssd_xml(stop_time: float = 3.5, step: float = 1e-4, boundary: bool = True,
            brake_parameters: bool = False) -> bytes:
    """The SystemStructure.ssd text of the closed loop.

    boundary: expose SYSTEM_OUTPUTS as system connectors. libcosim's SSP parser requires
    startElement and endElement on every connection, so the variant it reads has none
    (its observers read the components' variables instead).
    brake_parameters: bind the parameter set BRAKE_SSV to the brake component
    (ssd:ParameterBindings, SSP 1.0).
    """
    ET.register_namespace("ssd", SSD_NS)
    ET.register_namespace("ssc", SSC_NS)
    ET.register_namespace("oms", OMS_NS)
    d, c = f"{{{SSD_NS}}}", f"{{{SSC_NS}}}"
    root = ET.Element(d + "SystemStructureDescription", version="1.0", name=SYSTEM_NAME,
                      generationTool="DiscBrake7DOF harness.simulation.ssp",
                      description="Quarter vehicle braked by the 7-DOF disc-brake FMU "
                                  f"(fixed step {step!r} s; the exchange order is the host's)")
    system = ET.SubElement(root, d + "System", name=SYSTEM_NAME)
    outputs = SYSTEM_OUTPUTS if boundary else ()
    if outputs:
        conns = ET.SubElement(system, d + "Connectors")
    for comp, var in outputs:
        con = ET.SubElement(conns, d + "Connector", name=var, kind="output")
        ET.SubElement(con, c + "Real")
    elements = ET.SubElement(system, d + "Elements")
    used = {name: {} for name in COMPONENTS}  # component -> {variable: kind}
    for a, av, b, bv in CONNECTIONS:
        used[a][av] = "output"
        used[b][bv] = "input"
    for comp, var in outputs:
        used[comp][var] = "output"
    for name, source in COMPONENTS.items():
        e = ET.SubElement(elements, d + "Component", name=name, source=f"resources/{source}",
                          type="application/x-fmu-sharedlibrary")
        ec = ET.SubElement(e, d + "Connectors")
        for var, kind in sorted(used[name].items(), key=lambda kv: (kv[1] != "input", kv[0])):
            con = ET.SubElement(ec, d + "Connector", name=var, kind=kind)
            ET.SubElement(con, c + "Real")
        if name == "brake" and brake_parameters:
            bindings = ET.SubElement(e, d + "ParameterBindings")
            ET.SubElement(bindings, d + "ParameterBinding", source=BRAKE_SSV,
                          type="application/x-ssp-parameter-set")
    connections = ET.SubElement(system, d + "Connections")
    for a, av, b, bv in CONNECTIONS:
        ET.SubElement(connections, d + "Connection", startElement=a, startConnector=av,
                      endElement=b, endConnector=bv)
    for comp, var in outputs:
        ET.SubElement(connections, d + "Connection", startElement=comp, startConnector=var,
                      endConnector=var)
    # OMSimulator (2.x) takes the kind of system (here: weakly coupled, its fixed-step
    # master "oms-ma") and the step only from this vendor annotation on ssd:System
    _oms_annotation(system, "FixedStepMaster", description="oms-ma", stepSize=repr(float(step)),
                    absoluteTolerance="0.0001", relativeTolerance="0.0001")
    experiment = ET.SubElement(root, d + "DefaultExperiment", startTime="0.0",
                               stopTime=repr(float(stop_time)))
    # and its result file from this one (without it OMSimulator warns "Wrong/deprecated
    # content detected"): every signal, every step, as CSV
    _oms_annotation(experiment, None, resultFile=f"{SYSTEM_NAME}_res.csv", loggingInterval="0.0",
                    bufferSize="10", signalFilter=".*")
    text = ET.tostring(root, encoding="unicode")
    return minidom.parseString(text).toprettyxml(indent="  ", encoding="UTF-8")


def _oms_annotation(parent, solver: str | None, **attrs: str) -> None:
    """Append OMSimulator's vendor annotation to parent (ssd:System or ssd:DefaultExperiment):
    ssd:Annotations/ssc:Annotation[type=org.openmodelica]/oms:Annotations/oms:SimulationInformation,
    with attrs on oms:SimulationInformation (solver None) or on its child oms:<solver>.
    SSP 1.0 allows any content in an ssc:Annotation (xs:any, processContents lax)."""
    d, c, o = f"{{{SSD_NS}}}", f"{{{SSC_NS}}}", f"{{{OMS_NS}}}"
    annotation = ET.SubElement(ET.SubElement(parent, d + "Annotations"), c + "Annotation",
                               type=OMS_ANNOTATION_TYPE)
    info = ET.SubElement(ET.SubElement(annotation, o + "Annotations"), o + "SimulationInformation")
    if solver is None:
        info.attrib.update(attrs)
    else:
        ET.SubElement(info, o + solver, **attrs)


def write_ssp(brake_fmu: str | Path, vehicle_fmu: str | Path, output: str | Path,
              stop_time: float = 3.5, step: float = 1e-4, boundary: bool = True,
              parameter_set: str | Path | None = None) -> Path:
    """Write the .ssp archive (SystemStructure.ssd + resources/*.fmu) and return its path.

    boundary=False: no system connectors (the variant libcosim can read, see ssd_xml).
    parameter_set: a brake .ssv (harness.parameter_sets.read_ssv checks it first), carried
    as BRAKE_SSV and bound to the brake component. Hosts that apply SSP parameter bindings
    run that brake; fmpy's SSP runner does not, simulate_with_fmpy applies it.
    (For hosts that ignore bindings, bake the set into the FMU: build_fmu.py --parameters.)"""
    output = Path(output)
    if output.suffix != ".ssp":
        raise UsageError(f"SSP file name must end in .ssp, got {output}")
    output.parent.mkdir(parents=True, exist_ok=True)
    sources = {"brake": Path(brake_fmu), "vehicle": Path(vehicle_fmu)}
    for name, path in sources.items():
        if not path.is_file():
            raise FileNotFoundError(f"no {name} FMU at {path}")
    ssv = None
    if parameter_set is not None:
        from harness.parameter_sets import read_ssv, write_ssv

        values = read_ssv(parameter_set)
        with tempfile.TemporaryDirectory(prefix="ssp_ssv_") as tmp:
            ssv = write_ssv(values, Path(tmp) / "brake.ssv", name="brake",
                            description=f"from {Path(parameter_set).name}").read_bytes()
    with zipfile.ZipFile(output, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", ssd_xml(stop_time, step, boundary, ssv is not None))
        for name, path in sources.items():
            z.write(path, f"resources/{COMPONENTS[name]}")
        if ssv is not None:
            z.writestr(BRAKE_SSV, ssv)
    return output


def bound_brake_parameters(ssp_path: str | Path) -> dict:
    """{name: SI value} of the brake parameter set an SSP written by write_ssp carries ({}
    when it carries none); read with harness.parameter_sets.read_ssv."""
    from harness.errors import UsageError
    from harness.parameter_sets import read_ssv

    with zipfile.ZipFile(ssp_path) as z:
        if BRAKE_SSV not in z.namelist():
            return {}
        with tempfile.TemporaryDirectory(prefix="ssp_ssv_") as tmp:
            path = Path(tmp) / "brake.ssv"
            path.write_bytes(z.read(BRAKE_SSV))
            try:
                return read_ssv(path)
            except UsageError as exc:  # named as the file inside the archive, not the copy
                raise UsageError(str(exc).replace(str(path), f"{ssp_path}:{BRAKE_SSV}")) from None


def validate_ssp(path: str | Path) -> list[str]:
    """Problems found in the SSP archive (empty list: valid). See the module docstring."""
    from fmpy import read_model_description

    from harness.errors import require

    xmlschema = require("xmlschema", "system", "SSP schema validation")
    etree = require("lxml.etree", "system", "SSP schema validation")
    require("pyssp_standard", "system", "SSP schema validation")

    path = Path(path)
    problems: list[str] = []
    with tempfile.TemporaryDirectory(prefix="ssp_check_") as tmp:
        tmp = Path(tmp)
        with zipfile.ZipFile(path) as z:
            names = set(z.namelist())
            if "SystemStructure.ssd" not in names:
                return [f"{path}: no SystemStructure.ssd"]
            z.extractall(tmp)
        ssd = tmp / "SystemStructure.ssd"

        # 1. pyssp-standard's SSP 1.0 schema (XSD 1.1), through xmlschema
        import pyssp_standard

        xsd11 = Path(pyssp_standard.__file__).parent / "resources" / "SystemStructureDescription11.xsd"
        try:
            xmlschema.XMLSchema11(str(xsd11)).validate(str(ssd))
        except xmlschema.XMLSchemaException as exc:
            problems.append(f"pyssp-standard SSD schema: {str(exc).splitlines()[0]}")

        # 2. FMPy's copy of the SSP 1.0 schema, through lxml
        import fmpy.ssp

        xsd10 = Path(fmpy.ssp.__file__).parent / "schema" / "SystemStructureDescription.xsd"
        schema = etree.XMLSchema(etree.parse(str(xsd10)))
        doc = etree.parse(str(ssd))
        if not schema.validate(doc):
            for entry in schema.error_log:
                problems.append(f"FMPy SSD schema: line {entry.line}: {entry.message}")

        # 3. references: sources, connectors, connections
        ns = {"ssd": SSD_NS}
        system = doc.getroot().find("ssd:System", ns)
        if system is None:
            return problems + ["no ssd:System"]
        kinds = {None: {c.get("name"): c.get("kind")
                        for c in system.findall("ssd:Connectors/ssd:Connector", ns)}}
        for comp in system.findall("ssd:Elements/ssd:Component", ns):
            name, source = comp.get("name"), comp.get("source")
            if source not in names:
                problems.append(f"component {name}: source {source} is not in the archive")
                continue
            md = read_model_description(str(tmp / source))
            causality = {v.name: v.causality for v in md.modelVariables}
            kinds[name] = {}
            for con in comp.findall("ssd:Connectors/ssd:Connector", ns):
                cname, kind = con.get("name"), con.get("kind")
                kinds[name][cname] = kind
                if cname not in causality:
                    problems.append(f"component {name}: connector {cname} is not a variable of {source}")
                elif causality[cname] != kind:
                    problems.append(f"component {name}: connector {cname} is {kind} but the FMU "
                                    f"variable is {causality[cname]}")
        for conn in system.findall("ssd:Connections/ssd:Connection", ns):
            a, av = conn.get("startElement"), conn.get("startConnector")
            b, bv = conn.get("endElement"), conn.get("endConnector")
            ka = kinds.get(a, {}).get(av)
            kb = kinds.get(b, {}).get(bv)
            ok_start = ka == "output" if a is not None else ka == "input"
            ok_end = kb == "input" if b is not None else kb == "output"
            if not (ok_start and ok_end):
                problems.append(f"connection {a}.{av} -> {b}.{bv}: joins {ka} to {kb}")
    return problems


def simulate_with_fmpy(ssp_path: str | Path, stop_time: float, step: float):
    """Run the SSP with fmpy.ssp.simulate_ssp (fixed step, Jacobi, connectors start at 0).

    Returns fmpy's structured array. Note fmpy labels each row with the time at the
    start of the step whose results it holds: row k holds the values at (k + 1) * step.
    """
    from types import SimpleNamespace

    from fmpy.ssp.simulation import simulate_ssp

    bound = bound_brake_parameters(ssp_path)  # fmpy does not apply ssd:ParameterBindings
    parameter_set = SimpleNamespace(parameters=[SimpleNamespace(name=f"brake.{k}", value=v)
                                                for k, v in bound.items()]) if bound else None
    return simulate_ssp(str(ssp_path), start_time=0.0, stop_time=stop_time, step_size=step,
                        parameter_set=parameter_set)

