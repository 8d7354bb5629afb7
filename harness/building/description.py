"""What every FMU build shares: loading the sources being built, and the modelDescription.

pythonfmu 0.7.0 writes no units, no bounds and no InitialUnknowns, so after it builds the
archive the modelDescription.xml is rewritten from the FMU's own interface tables (those of
the sources being built): UnitDefinitions with display units (MPa, bar, rpm, ...), a unit on
every Real, lower bounds, and the ModelStructure/InitialUnknowns that FMI 2.0 requires for
calculated outputs (for the vehicle also explicit output dependencies, so importers see no
algebraic loop through brake_torque -> disc_speed). The native builds derive their
descriptions from the same rewritten XML. Nothing here builds: harness.building.pythonfmu and
harness.building.native_build do.
"""
from __future__ import annotations

import hashlib
import importlib
import importlib.util
import sys
import zipfile
from pathlib import Path
from xml.dom import minidom
from xml.etree import ElementTree as ET

from harness.paths import FMU_SRC

FOUNDATION = "fmi_slave.py"  # the slave foundation (and FMI-boundary guard) every FMU ships


# ---------------------------------------------------------------------------- modelDescription

def parse_bare(xml_text: bytes) -> ET.Element:
    """Parse a modelDescription, dropping pythonfmu's pretty-print whitespace."""
    root = ET.fromstring(xml_text)
    for elem in root.iter():
        elem.text = elem.text if (elem.text and elem.text.strip()) else None
        elem.tail = None
    return root


def add_units(root: ET.Element, units_of: dict, minimum: dict, unit_table: dict) -> None:
    """Put unit, displayUnit and min on every Real, and the UnitDefinitions of the units used.

    units_of: name -> (unit, displayUnit or None); minimum: name -> min attribute text;
    unit_table: unit -> (SI base-unit exponents, {display unit: factor}).
    """
    used = set()
    for sv in root.find("ModelVariables").findall("ScalarVariable"):
        real = sv.find("Real")
        if real is None:
            continue
        name = sv.get("name")
        unit, display = units_of[name]
        real.set("unit", unit)
        used.add(unit)
        if display:
            real.set("displayUnit", display)
        if name in minimum:
            real.set("min", minimum[name])
    # schema order: UnitDefinitions, TypeDefinitions, LogCategories, DefaultExperiment,
    # VendorAnnotations, ModelVariables, ModelStructure
    unit_defs = ET.Element("UnitDefinitions")
    for unit in sorted(used):
        exps, displays = unit_table[unit]
        u = ET.SubElement(unit_defs, "Unit", name=unit)
        ET.SubElement(u, "BaseUnit", {k: str(v) for k, v in exps.items()})
        for dname, factor in displays.items():
            ET.SubElement(u, "DisplayUnit", name=dname, factor=repr(factor))
    first_allowed = next(i for i, c in enumerate(root)
                         if c.tag in ("TypeDefinitions", "LogCategories", "DefaultExperiment",
                                      "VendorAnnotations", "ModelVariables"))
    root.insert(first_allowed, unit_defs)


def pretty(root: ET.Element) -> bytes:
    return minidom.parseString(ET.tostring(root, encoding="unicode")).toprettyxml(
        indent="  ", encoding="UTF-8")


def load_sources(path: Path):
    """Import the module file or package folder `path` under a private name (the tables of
    the sources being built, not a discbrake7dof the process may have imported)."""
    path = Path(path)
    name = f"_{path.stem}_build_" + hashlib.sha1(str(path).encode()).hexdigest()[:12]
    if name not in sys.modules:
        if path.is_dir():
            spec = importlib.util.spec_from_file_location(
                name, path / "__init__.py", submodule_search_locations=[str(path)])
        else:
            spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    return sys.modules[name]


def exact_starts(root, values: dict) -> None:
    """Write the start value of each Real named in `values` as repr(value) where the start
    pythonfmu wrote is that value rounded (it prints 16 digits): a host, or fmu_brake, that
    reads the modelDescription then gets the slave's own value, not one 1 ulp off."""
    for sv in root.find("ModelVariables").findall("ScalarVariable"):
        real = sv.find("Real")
        name = sv.get("name")
        if real is None or name not in values or real.get("start") is None:
            continue
        v = float(values[name])
        if abs(float(real.get("start")) - v) <= 1e-15 * abs(v):
            real.set("start", repr(v))


def patch_brake_description(xml_text: bytes, src: Path = FMU_SRC) -> bytes:
    """Add units, display units, bounds and InitialUnknowns to the brake FMU's
    modelDescription, from the interface tables of the discbrake7dof package in `src`."""
    core = load_sources(Path(src) / "discbrake7dof").__name__
    interface = importlib.import_module(f"{core}.interface")
    stepper = importlib.import_module(f"{core}.stepper")
    root = parse_bare(xml_text)
    units_of = {name: (spec[0], spec[1]) for name, spec in interface.INPUTS.items()}
    units_of.update({name: (spec[0], spec[1]) for name, spec in interface.OUTPUTS.items()})
    units_of.update({name: (spec[0], spec[1]) for name, spec in interface.PARAMETERS.items()})
    units_of.update({name: (spec[1], None) for name, spec in interface.SETTINGS.items()
                     if spec[0] == "Real"})
    minimum = {name: "0" for name in interface.PARAMETERS}
    minimum["max_step"] = repr(stepper.MIN_MAX_STEP)
    add_units(root, units_of, minimum, interface.UNITS)

    physics = importlib.import_module(f"{core}.physics")
    exact_starts(root, physics.Parameters().as_dict())

    # ModelStructure: every output is calculated during initialization -> InitialUnknowns
    structure = root.find("ModelStructure")
    outputs = structure.find("Outputs")
    if outputs is not None and structure.find("InitialUnknowns") is None:
        init = ET.SubElement(structure, "InitialUnknowns")
        for unknown in outputs.findall("Unknown"):
            ET.SubElement(init, "Unknown", index=unknown.get("index"))
    return pretty(root)


def patch_vehicle_description(xml_text: bytes, src: Path = FMU_SRC / "vehicle") -> bytes:
    """Add units, bounds, output dependencies and InitialUnknowns to the vehicle FMU's
    modelDescription, from the tables of quarter_vehicle.py in `src`."""
    qv = load_sources(Path(src) / "quarter_vehicle.py")
    root = parse_bare(xml_text)
    units_of = {n: (s[0], s[1]) for n, s in qv.INPUTS.items()}
    units_of.update({n: (s[0], s[1]) for n, s in qv.OUTPUTS.items()})
    units_of.update({n: (s[0], s[1]) for n, s in qv.PARAMETERS.items()})
    minimum = {n: repr(float(s[3])) for n, s in qv.PARAMETERS.items()}
    add_units(root, units_of, minimum, qv.UNITS)
    index_of = {sv.get("name"): k for k, sv in
                enumerate(root.find("ModelVariables").findall("ScalarVariable"), start=1)}

    # ModelStructure: explicit dependencies (the outputs depend on the state only, except the
    # line pressure, which is driver_pressure itself when tau_hydraulic = 0)
    deps = {n: s[3] for n, s in qv.OUTPUTS.items()}
    deps.update({n: () for n in qv.INTEGER_OUTPUTS})
    structure = root.find("ModelStructure")
    for child in list(structure):
        structure.remove(child)
    outputs = ET.SubElement(structure, "Outputs")
    init = ET.SubElement(structure, "InitialUnknowns")
    for name in sorted(deps, key=index_of.get):
        dep = " ".join(str(index_of[d]) for d in deps[name])
        kind = " ".join("dependent" for _ in deps[name])
        attrs = {"index": str(index_of[name]), "dependencies": dep}
        if dep:
            attrs["dependenciesKind"] = kind
        ET.SubElement(outputs, "Unknown", attrs)
        ET.SubElement(init, "Unknown", {"index": str(index_of[name]), "dependencies": dep})
    return pretty(root)


BAKED = "resources/parameter_set.json"
"""The file a build with a baked parameter set carries (its values and where they came from)."""


def baked_source(path: str | Path) -> str | None:
    """Where the parameter set baked into the FMU at path came from (the .ssv's name), or None
    for a build without one."""
    import json

    try:
        with zipfile.ZipFile(path) as z:
            if BAKED not in z.namelist():
                return None
            try:
                return str(json.loads(z.read(BAKED)).get("source") or "a parameter set")
            except (ValueError, AttributeError):
                return "a parameter set"
    except (OSError, zipfile.BadZipFile):
        return None
