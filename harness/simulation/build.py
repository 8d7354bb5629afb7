"""Build the project's FMUs (FMI 2.0 Co-Simulation) with pythonfmu.

The FMU sources come with the package (harness.paths.FMU_SRC).

    python -m harness.simulation.build {brake,vehicle} [--output PATH.fmu]

(build_fmu.py and build_vehicle_fmu.py at the top of a checkout are the same command
line for one FMU each.)

* ``brake``: DiscBrake7DOF.fmu, the slave fmu_src/DiscBrake7DOF.py with the
  discbrake7dof package and the slave foundation fmi_slave.py;
* ``vehicle``: QuarterVehicle.fmu, fmu_src/vehicle/QuarterVehicle.py with the model
  quarter_vehicle.py and fmi_slave.py. Its disc_speed and brake_pressure outputs feed
  the brake FMU's inputs, the brake FMU's brake_torque feeds back.

``--native`` builds the native C build of either instead (no Python in the host):
``brake --native`` the twin (native_build.py), ``vehicle --native``
QuarterVehicle-native.fmu (native_vehicle.py).

pythonfmu 0.7.0 writes no units, no bounds and no InitialUnknowns, so after it builds
the archive the modelDescription.xml is rewritten from the FMU's own interface tables
(those of the sources being built): UnitDefinitions with display units (MPa, bar,
rpm, ...), a unit on every Real, lower bounds, and the ModelStructure/InitialUnknowns
that FMI 2.0 requires for calculated outputs (for the vehicle also explicit output
dependencies, so importers see no algebraic loop through brake_torque -> disc_speed).
The results pass fmpy.validation.validate_fmu with no problems.

The harness builds in a fresh interpreter (``run_builder``, ``build_fmu``,
``ensure_fmu``): a process that already ran an FMU of the same name would keep
running the old code.
"""
from __future__ import annotations

import argparse
import functools
import hashlib
import importlib
import importlib.util
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path
from xml.dom import minidom
from xml.etree import ElementTree as ET

from harness.paths import DEFAULT_FMU, DEFAULT_VEHICLE_FMU, FMU_SRC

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


def _pretty(root: ET.Element) -> bytes:
    return minidom.parseString(ET.tostring(root, encoding="unicode")).toprettyxml(
        indent="  ", encoding="UTF-8")


def _load(path: Path):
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
    core = _load(Path(src) / "discbrake7dof").__name__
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
    return _pretty(root)


def patch_vehicle_description(xml_text: bytes, src: Path = FMU_SRC / "vehicle") -> bytes:
    """Add units, bounds, output dependencies and InitialUnknowns to the vehicle FMU's
    modelDescription, from the tables of quarter_vehicle.py in `src`."""
    qv = _load(Path(src) / "quarter_vehicle.py")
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
    return _pretty(root)


# ---------------------------------------------------------------------------- the build

def build_slave(src_dir: Path, slave: str, project: list, output: Path, patch,
                extra_files: dict | None = None) -> Path:
    """Build a pythonfmu slave (src_dir/slave with the project files or folders beside it)
    into output, with its modelDescription passed through patch(xml, copied src_dir);
    return output.

    project: names in src_dir, or paths elsewhere (copied beside the slave);
    extra_files: {file name: bytes} written beside the slave and shipped with it."""
    from pythonfmu.builder import FmuBuilder

    output = Path(output).resolve()
    output.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="fmu_build_") as tmp:
        tmp = Path(tmp)
        # build from a clean copy so no __pycache__ or stray files get in (and nothing is
        # written into the sources, which may be an installed package)
        src = tmp / "src"
        shutil.copytree(src_dir, src, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        for item in map(Path, project):
            if item.is_absolute():
                shutil.copy(item, src / item.name)
        for name, data in (extra_files or {}).items():
            (src / name).write_bytes(data)
        raw = FmuBuilder.build_FMU(src / slave, dest=tmp / "raw.fmu",
                                   project_files=[src / Path(item).name for item in project]
                                   + [src / name for name in (extra_files or {})],
                                   canGetAndSetFMUstate=True, canSerializeFMUstate=True)
        repack(raw, output, functools.partial(patch, src=src))
    return output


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


#: FMU -> (the source folder of its slave, the slave, the project files packed beside it)
PACKED = {"brake": (FMU_SRC, "DiscBrake7DOF.py", ("discbrake7dof", FMU_SRC / FOUNDATION)),
          "vehicle": (FMU_SRC / "vehicle", "QuarterVehicle.py",
                      ("quarter_vehicle.py", FMU_SRC / FOUNDATION))}


def build_brake(output: str | Path = DEFAULT_FMU, parameters: dict | None = None,
                source: str | None = None) -> Path:
    """Build DiscBrake7DOF.fmu at output in this process; return its path.

    parameters: {name: SI value} baked in as the FMU's start values (a brake of your own;
    read them from an .ssv with harness.parameter_sets.read_ssv); source: where they came
    from, named in the FMU's description. Every build gets a new GUID (pythonfmu)."""
    extra, patch = None, patch_brake_description
    if parameters:
        import json

        record = {"source": source or "parameters given to the build",
                  "values": {k: v for k, v in parameters.items()}}
        extra = {"parameter_set.json": json.dumps(record, indent=1).encode()}

        def patch(xml_text, src=FMU_SRC):
            root = ET.fromstring(patch_brake_description(xml_text, src))
            exact_starts(root, {k: v for k, v in record["values"].items()
                                if isinstance(v, float)})
            root.set("description", root.get("description", "") + "; parameters from "
                     + record["source"] + ": " + ", ".join(f"{k}={v:g}" for k, v in
                                                          sorted(record["values"].items())))
            return _pretty(parse_bare(ET.tostring(root)))
    src_dir, slave, project = PACKED["brake"]
    return build_slave(src_dir, slave, list(project), output, patch, extra_files=extra)


def build_vehicle(output: str | Path = DEFAULT_VEHICLE_FMU) -> Path:
    """Build QuarterVehicle.fmu at output in this process; return its path."""
    src_dir, slave, project = PACKED["vehicle"]
    return build_slave(src_dir, slave, list(project), output, patch_vehicle_description)


#: FMU -> (in-process build routine, default output, one-line description)
TARGETS = {
    "brake": (build_brake, DEFAULT_FMU, "Build the DiscBrake7DOF FMU (FMI 2.0 Co-Simulation) "
                                        "with pythonfmu."),
    "vehicle": (build_vehicle, DEFAULT_VEHICLE_FMU, "Build the QuarterVehicle FMU (FMI 2.0 "
                                                    "Co-Simulation) with pythonfmu."),
}
#: the build scripts of a checkout, by the FMU they build
SCRIPTS = {"build_fmu.py": "brake", "build_vehicle_fmu.py": "vehicle"}


def check_baked(values: dict, label: str, allow_implausible: bool = False) -> None:
    """UsageError when the brake of a parameter set to bake (on the paper's other values) fails
    the checks of the brake as a whole (harness.analysis.plausibility) or a parameter's range
    (harness.units.check_parameter), unless allow_implausible."""
    from dataclasses import fields

    from harness import units
    from harness.analysis import plausibility
    from harness.operating_point import parameters_from, split_overrides
    from harness.paper import PARAMETERS

    p = parameters_from(split_overrides(values)[0], PARAMETERS)
    with units.implausible_allowed(allow_implausible):
        plausibility.check(p, label)
        for f in fields(p):
            units.check_parameter(f.name, getattr(p, f.name), label)


def main(argv=None, target: str | None = None) -> int:
    """The build command line: [TARGET] --output PATH.fmu (TARGET fixed by the scripts)."""
    description = TARGETS[target][2] if target else __doc__.splitlines()[0]
    parser = argparse.ArgumentParser(
        description=description, prog=None if target else "python -m harness.simulation.build")
    if target is None:
        parser.add_argument("target", choices=sorted(TARGETS), help="which FMU to build")
    parser.add_argument("--output", "-o", type=Path, default=None,
                        help="where to write the FMU (default: artifacts/<name>.fmu, see "
                             "harness.paths.ARTIFACTS)")
    if target in (None, "brake"):
        parser.add_argument("--native", action="store_true",
                            help="build the native C twin instead (artifacts/DiscBrake7DOF-native.fmu; "
                                 "vehicle: artifacts/QuarterVehicle-native.fmu): "
                                 "FMI 2.0 CS compiled here with the system C compiler, no Python "
                                 "needed by the host; exit 2 if no compiler)")
    if target == "vehicle":
        parser.add_argument("--native", action="store_true",
                            help="build the native C quarter vehicle instead "
                                 "(artifacts/QuarterVehicle-native.fmu: FMI 2.0 CS compiled here "
                                 "with the system C compiler, no Python needed by the host; exit 2 "
                                 "if no compiler)")
        parser.add_argument("--fmi-version", type=int, choices=(2, 3), default=2,
                            help="with --native: 2 (default, QuarterVehicle-native.fmu) or 3 (FMI 3.0 "
                                 "Co-Simulation, artifacts/QuarterVehicle-fmi3.fmu)")
    if target in (None, "brake"):
        parser.add_argument("--fmi-version", type=int, choices=(2, 3), default=2,
                            help="with --native: 2 (default, DiscBrake7DOF-native.fmu) or 3 (FMI 3.0 "
                                 "Co-Simulation, artifacts/DiscBrake7DOF-fmi3.fmu)")
        parser.add_argument("--parameters", metavar="FILE.ssv", type=Path, default=None,
                            help="bake this SSP parameter set in as the brake FMU's start values "
                                 "(a new GUID; the description names the file); needs --output, "
                                 "not a default build's path")
        parser.add_argument("--allow-implausible", action="store_true",
                            help="bake a parameter set that fails the checks of the brake as a "
                                 "whole (docs/cli.md, 'The brake checked as a whole') anyway")
    args = parser.parse_args(argv)
    which = target or args.target
    build, default_output, _ = TARGETS[which]
    if getattr(args, "native", False) and which == "vehicle":
        from harness.simulation import native_build, native_vehicle

        if getattr(args, "parameters", None) is not None:
            parser.error("--parameters is the brake FMU's: not with vehicle --native")
        version = args.fmi_version
        build = functools.partial(native_vehicle.build_native_vehicle, fmi_version=version)
        default_output = (native_vehicle.DEFAULT_NATIVE_VEHICLE_FMU if version == 2
                          else native_vehicle.DEFAULT_FMI3_VEHICLE_FMU)
        reason = native_build.unavailable_reason()
        if reason:
            print(f"{parser.prog}: error: cannot build the native vehicle: {reason}", file=sys.stderr)
            return 2
    elif getattr(args, "native", False):
        from harness.simulation import native_build

        version = args.fmi_version
        build = functools.partial(native_build.build_native, fmi_version=version)
        default_output = native_build.DEFAULT_NATIVE_FMU if version == 2 else native_build.DEFAULT_FMI3_FMU
        reason = native_build.unavailable_reason()
        if reason:
            print(f"{parser.prog}: error: cannot build the native twin: {reason}", file=sys.stderr)
            return 2
    if getattr(args, "fmi_version", 2) != 2 and not getattr(args, "native", False):
        parser.error("--fmi-version 3 is the native builds': give --native too")
    baked = getattr(args, "parameters", None)
    if baked is not None and which != "brake":
        parser.error("--parameters bakes a brake parameter set: build the brake FMU")
    if baked is not None:
        # a build with a parameter set never takes a default build's place: the verbs run
        # the default builds without --fmu (vehicle --brake native, cross-check)
        named = f"{default_output.with_name(f'{default_output.stem}-{baked.stem}.fmu')}"
        if args.output is None:
            parser.error(f"--parameters {baked} needs --output: a build with a parameter set never "
                         f"replaces the default build {default_output}, which the verbs run "
                         f"without --fmu (e.g. --output {named})")
        if args.output.absolute() in {p.absolute() for p in default_builds()}:
            parser.error(f"--output {args.output}: that is where a default build goes, which the "
                         f"verbs run without --fmu; a build with --parameters {baked} goes "
                         f"elsewhere (e.g. --output {named})")
    output = args.output or default_output
    if output.suffix != ".fmu":
        parser.error(f"--output must end in .fmu, got {output}")
    from harness.options import unwritable

    why = "is a folder, not a file" if output.is_dir() else unwritable(output, create_parents=True)
    if why:
        print(f"{parser.prog}: error: --output {output}: {why}", file=sys.stderr)
        return 2
    if getattr(args, "parameters", None) is not None:
        from harness.errors import UsageError
        from harness.parameter_sets import read_ssv

        if which != "brake":
            parser.error("--parameters bakes a brake parameter set: build the brake FMU")
        try:
            values = read_ssv(args.parameters)
            check_baked(values, str(args.parameters), args.allow_implausible)
        except UsageError as exc:
            print(f"{parser.prog}: error: {exc}", file=sys.stderr)
            return 2
        print(f"wrote {build(output, values, source=args.parameters.name)}")
        return 0
    print(f"wrote {build(output)}")
    return 0


def default_builds() -> tuple:
    """The FMUs the verbs build and run when no --fmu names one (none of them may be a build
    with a baked parameter set)."""
    from harness.paths import DEFAULT_NATIVE_FMU, DEFAULT_NATIVE_VEHICLE_FMU
    from harness.simulation.native_build import DEFAULT_FMI3_FMU

    return (DEFAULT_FMU, DEFAULT_VEHICLE_FMU, DEFAULT_NATIVE_FMU, DEFAULT_FMI3_FMU,
            DEFAULT_NATIVE_VEHICLE_FMU)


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


# ---------------------------------------------------------------------------- fresh process

def run_builder(script: str, output: str | Path, parameter_set: str | Path | None = None) -> Path:
    """Build an FMU in a new interpreter (``python -m harness.simulation.build``); return
    output. script: "brake" or "vehicle", or the name of the build script of a checkout
    ("build_fmu.py", "build_vehicle_fmu.py") that builds it; parameter_set: an .ssv baked
    into the brake FMU as its start values."""
    target = SCRIPTS.get(script, script)
    if target not in TARGETS:
        raise ValueError(f"unknown FMU {script!r}: one of {sorted(TARGETS)} or {sorted(SCRIPTS)}")
    output = Path(output)
    extra = ["--parameters", str(parameter_set)] if parameter_set is not None else []
    proc = subprocess.run([sys.executable, "-m", "harness.simulation.build", target,
                           "--output", str(output), *extra], capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"building {target} FMU failed:\n{proc.stdout}{proc.stderr}")
    return output


def build_fmu(output: str | Path = DEFAULT_FMU, parameter_set: str | Path | None = None) -> Path:
    """Build the brake FMU in a new interpreter (with parameter_set, an .ssv, baked in as
    its start values); return the FMU path."""
    return run_builder("brake", output, parameter_set)


def stale(script: str, path: str | Path) -> str | None:
    """Why the FMU at path is not the default build of the current sources of `script`'s FMU
    (a Python file of its resources/ that differs from the source, a source file it lacks, or a
    baked parameter set), or None if it is."""
    target = SCRIPTS.get(script, script)
    src_dir, slave, project = PACKED[target]
    sources = {slave: src_dir / slave}
    for item in project:
        item = Path(item) if Path(item).is_absolute() else src_dir / item
        if item.is_dir():
            sources.update({f"{item.name}/{f.relative_to(item).as_posix()}": f
                            for f in sorted(item.rglob("*.py")) if "__pycache__" not in f.parts})
        else:
            sources[item.name] = item
    baked = baked_source(path)
    if baked is not None:
        return f"it is a build with the parameter set {baked} baked in, not the default build"
    try:
        with zipfile.ZipFile(path) as fmu:
            for rel, src in sources.items():
                try:
                    packed = fmu.read("resources/" + rel)
                except KeyError:
                    return f"{rel} is not in it"
                if packed != src.read_bytes():
                    return f"{rel} changed since it was built"
    except zipfile.BadZipFile:
        return "it is not a readable FMU (zip) file"
    return None


def ensure_built(script: str, path: str | Path, rebuild: bool = False) -> Path:
    """The default FMU at path, built by run_builder(script) first if it is missing, was
    built from other sources than the current ones (an older version of the tool: it is
    rebuilt, with a note on stderr), or rebuild is set. Never called for an FMU the user
    named (an explicit --fmu is used as it is)."""
    path = Path(path)
    reason = None if rebuild or not path.is_file() else stale(script, path)
    if reason:
        print(f"note: rebuilding {path}: {reason}", file=sys.stderr)
    if rebuild or not path.is_file() or reason:
        run_builder(script, path)
    return path


def ensure_fmu(path: str | Path = DEFAULT_FMU, rebuild: bool = False) -> Path:
    """The brake FMU at path, built first if it is missing (or rebuild is set)."""
    return ensure_built("brake", path, rebuild)


if __name__ == "__main__":
    sys.exit(main())
