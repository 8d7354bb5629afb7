#!/usr/bin/env python3
"""Build the QuarterVehicle FMU (FMI 2.0 Co-Simulation) with pythonfmu.

    python build_vehicle_fmu.py [--output artifacts/QuarterVehicle.fmu]

The quarter-vehicle model (fmu_src/vehicle/) drives the DiscBrake7DOF brake FMU:
its disc_speed and brake_pressure outputs feed the brake FMU's inputs, the brake
FMU's brake_torque feeds back. As for the brake FMU (build_fmu.py), the
modelDescription.xml written by pythonfmu 0.7.0 is post-processed: units and
display units on every Real, lower bounds on the parameters, and the
ModelStructure with explicit output dependencies and InitialUnknowns, so that
fmpy.validation.validate_fmu reports no problems.
"""
from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from xml.dom import minidom
from xml.etree import ElementTree as ET

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from build_fmu import GUARD, add_units, build_slave, cli, parse_bare  # noqa: E402  (shared with the brake FMU)
VEHICLE_SRC = HERE / "fmu_src" / "vehicle"
SLAVE = VEHICLE_SRC / "QuarterVehicle.py"
MODEL = VEHICLE_SRC / "quarter_vehicle.py"
DEFAULT_OUTPUT = HERE / "artifacts" / "QuarterVehicle.fmu"


def _model_module():
    spec = importlib.util.spec_from_file_location("_quarter_vehicle_build", MODEL)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def patch_model_description(xml_text: bytes) -> bytes:
    """Add units, bounds, output dependencies and InitialUnknowns to pythonfmu's XML."""
    qv = _model_module()
    root = parse_bare(xml_text)
    units_of = {n: (s[0], s[1]) for n, s in qv.INPUTS.items()}
    units_of.update({n: (s[0], s[1]) for n, s in qv.OUTPUTS.items()})
    units_of.update({n: (s[0], s[1]) for n, s in qv.PARAMETERS.items()})
    minimum = {n: repr(float(s[3])) for n, s in qv.PARAMETERS.items()}
    add_units(root, units_of, minimum, qv.UNITS)
    index_of = {sv.get("name"): k for k, sv in
                enumerate(root.find("ModelVariables").findall("ScalarVariable"), start=1)}

    # ModelStructure: explicit dependencies (the outputs depend on the state only, except the
    # line pressure, which is driver_pressure itself when tau_hydraulic = 0), so importers see
    # no algebraic loop through brake_torque -> disc_speed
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
    text = ET.tostring(root, encoding="unicode")
    return minidom.parseString(text).toprettyxml(indent="  ", encoding="UTF-8")


def build(output: Path = DEFAULT_OUTPUT) -> Path:
    """Build the FMU at output and return its path."""
    return build_slave(VEHICLE_SRC, SLAVE.name, [MODEL.name, GUARD], output, patch_model_description)


def main(argv=None) -> int:
    return cli(__doc__.splitlines()[1], DEFAULT_OUTPUT, build, argv)


if __name__ == "__main__":
    sys.exit(main())
