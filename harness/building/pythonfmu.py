"""Build the project's pythonfmu FMUs (FMI 2.0 Co-Simulation), in this process or a fresh one.

The FMU sources come with the package (harness.paths.FMU_SRC).

* ``brake``: DiscBrake7DOF.fmu, the slave fmu_src/DiscBrake7DOF.py with the
  discbrake7dof package and the slave foundation fmi_slave.py;
* ``vehicle``: QuarterVehicle.fmu, fmu_src/vehicle/QuarterVehicle.py with the model
  quarter_vehicle.py and fmi_slave.py. Its disc_speed and brake_pressure outputs feed
  the brake FMU's inputs, the brake FMU's brake_torque feeds back.

The modelDescription pythonfmu writes is completed by harness.building.description. The
harness builds in a fresh interpreter (``run_builder``, ``build_fmu``, ``ensure_fmu``,
running ``python -m harness.building``): a process that already ran an FMU of the same
name would keep running the old code.
"""
from __future__ import annotations

import functools
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

from harness.building.description import (FOUNDATION, baked_source, exact_starts, parse_bare,
                                          patch_brake_description, patch_vehicle_description,
                                          pretty)
from harness.paths import DEFAULT_FMU, DEFAULT_VEHICLE_FMU, FMU_SRC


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
            return pretty(parse_bare(ET.tostring(root)))
    src_dir, slave, project = PACKED["brake"]
    return build_slave(src_dir, slave, list(project), output, patch, extra_files=extra)


def build_vehicle(output: str | Path = DEFAULT_VEHICLE_FMU) -> Path:
    """Build QuarterVehicle.fmu at output in this process; return its path."""
    src_dir, slave, project = PACKED["vehicle"]
    return build_slave(src_dir, slave, list(project), output, patch_vehicle_description)


#: the build scripts of a checkout, by the FMU they build
SCRIPTS = {"build_fmu.py": "brake", "build_vehicle_fmu.py": "vehicle"}


# ---------------------------------------------------------------------------- fresh process

def run_build(cmd: list) -> subprocess.CompletedProcess:
    """cmd (a build, ``python -m harness.building ...``) in a new interpreter, its output
    captured. If this process is interrupted meanwhile (Ctrl-C, or SIGTERM raised as an
    exception), the build is asked to stop (SIGTERM: it ends its compilers and removes what
    it made), killed if it has not within 5 s, and the interruption raised on (subprocess.run
    would SIGKILL it at once, leaving its compilers running and their files behind)."""
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            stdin=subprocess.DEVNULL)
    try:
        out, err = proc.communicate()
    except BaseException:
        proc.terminate()
        try:
            proc.communicate(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()
        raise
    return subprocess.CompletedProcess(cmd, proc.returncode, out, err)


def run_builder(script: str, output: str | Path, parameter_set: str | Path | None = None) -> Path:
    """Build an FMU in a new interpreter (``python -m harness.building``); return
    output. script: "brake" or "vehicle", or the name of the build script of a checkout
    ("build_fmu.py", "build_vehicle_fmu.py") that builds it; parameter_set: an .ssv baked
    into the brake FMU as its start values."""
    target = SCRIPTS.get(script, script)
    if target not in PACKED:
        raise ValueError(f"unknown FMU {script!r}: one of {sorted(PACKED)} or {sorted(SCRIPTS)}")
    output = Path(output)
    extra = ["--parameters", str(parameter_set)] if parameter_set is not None else []
    proc = run_build([sys.executable, "-m", "harness.building", target,
                      "--output", str(output), *extra])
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
