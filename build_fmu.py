#!/usr/bin/env python3
"""Build the DiscBrake7DOF FMU (FMI 2.0 Co-Simulation) with pythonfmu.

    python build_fmu.py [--output artifacts/DiscBrake7DOF.fmu]

pythonfmu 0.7.0 writes no units, no bounds and no InitialUnknowns, so after it
builds the archive this script rewrites modelDescription.xml: UnitDefinitions
with display units (MPa, bar, rpm, ...), a unit on every Real, and the
ModelStructure/InitialUnknowns that FMI 2.0 requires for calculated outputs.
The result passes fmpy.validation.validate_fmu with no problems.
"""
from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import zipfile
from pathlib import Path
from xml.dom import minidom
from xml.etree import ElementTree as ET

HERE = Path(__file__).resolve().parent
FMU_SRC = HERE / "fmu_src"
SLAVE = FMU_SRC / "DiscBrake7DOF.py"
CORE = FMU_SRC / "discbrake7dof"
GUARD = FMU_SRC / "fmi_guard.py"  # the FMI-boundary guard every slave of this project ships
DEFAULT_OUTPUT = HERE / "artifacts" / "DiscBrake7DOF.fmu"


def _interface():
    """The FMU's variable tables and its stepper (for the bound on max_step), from fmu_src/."""
    sys.path.insert(0, str(FMU_SRC))
    try:
        from discbrake7dof import interface, stepper
    finally:
        sys.path.remove(str(FMU_SRC))
    return interface, stepper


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


def patch_model_description(xml_text: bytes) -> bytes:
    """Add units, display units, bounds and InitialUnknowns to pythonfmu's modelDescription."""
    interface, stepper = _interface()
    root = parse_bare(xml_text)
    units_of = {name: (spec[0], spec[1]) for name, spec in interface.INPUTS.items()}
    units_of.update({name: (spec[0], spec[1]) for name, spec in interface.OUTPUTS.items()})
    units_of.update({name: (spec[0], spec[1]) for name, spec in interface.PARAMETERS.items()})
    units_of.update({name: (spec[1], None) for name, spec in interface.SETTINGS.items()
                     if spec[0] == "Real"})
    minimum = {name: "0" for name in interface.PARAMETERS}
    minimum["max_step"] = repr(stepper.MIN_MAX_STEP)
    add_units(root, units_of, minimum, interface.UNITS)

    # ModelStructure: every output is calculated during initialization -> InitialUnknowns
    structure = root.find("ModelStructure")
    outputs = structure.find("Outputs")
    if outputs is not None and structure.find("InitialUnknowns") is None:
        init = ET.SubElement(structure, "InitialUnknowns")
        for unknown in outputs.findall("Unknown"):
            ET.SubElement(init, "Unknown", index=unknown.get("index"))
    text = ET.tostring(root, encoding="unicode")
    return minidom.parseString(text).toprettyxml(indent="  ", encoding="UTF-8")


def build(output: Path = DEFAULT_OUTPUT) -> Path:
    """Build the FMU at output and return its path."""
    return build_slave(FMU_SRC, SLAVE.name, [CORE.name, GUARD.name], output, patch_model_description)


def build_slave(src_dir: Path, slave: str, project: list, output: Path, patch) -> Path:
    """Build a pythonfmu slave (src_dir/slave with the project files or folders beside it)
    into output, with its modelDescription passed through patch; return output.

    project: names in src_dir, or paths elsewhere (copied beside the slave)."""
    from pythonfmu.builder import FmuBuilder

    output = Path(output).resolve()
    output.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="fmu_build_") as tmp:
        tmp = Path(tmp)
        # build from a clean copy so no __pycache__ or stray files get in
        src = tmp / "src"
        shutil.copytree(src_dir, src, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        for item in map(Path, project):
            if item.is_absolute():
                shutil.copy(item, src / item.name)
        raw = FmuBuilder.build_FMU(src / slave, dest=tmp / "raw.fmu",
                                   project_files=[src / Path(item).name for item in project],
                                   canGetAndSetFMUstate=True, canSerializeFMUstate=True)
        repack(raw, output, patch)
    return output


def cli(description: str, default_output: Path, build_fn, argv=None) -> int:
    """The command line shared by the build scripts: --output PATH.fmu."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--output", "-o", type=Path, default=default_output,
                        help=f"where to write the FMU (default {default_output.relative_to(HERE)})")
    args = parser.parse_args(argv)
    if args.output.suffix != ".fmu":
        parser.error(f"--output must end in .fmu, got {args.output}")
    print(f"wrote {build_fn(args.output)}")
    return 0


def repack(raw: Path, output: Path, patch) -> Path:
    """Copy the FMU archive raw to output with modelDescription.xml passed through patch."""
    tmp_out = Path(str(output) + ".part")
    with zipfile.ZipFile(raw) as zin, zipfile.ZipFile(tmp_out, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = patch(data)
            zout.writestr(item.filename, data)
    tmp_out.replace(output)
    return output


def main(argv=None) -> int:
    return cli(__doc__.splitlines()[1], DEFAULT_OUTPUT, build, argv)


if __name__ == "__main__":
    sys.exit(main())
