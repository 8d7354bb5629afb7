"""`pip install .` (not editable) works from any folder (issue 10, defect 4).

A wheel is built from a copy of the checkout and unpacked into a temp dir; in a child
process whose PYTHONPATH is the unpacked wheel (it shadows the editable install) and
whose working folder is an empty temp folder, ``python -m harness run`` must build the
FMU from the sources shipped in the package into ./artifacts of that folder, run the
paper cases, and write nothing into the package.
"""
from __future__ import annotations

import importlib.util
import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
import setuptools

from harness.paths import REPO

pytestmark = pytest.mark.skipif(REPO is None, reason="needs the checkout to build a wheel from")

#: what the package needs from the checkout, besides pyproject.toml and README.md
SOURCES = ("harness", "fmu_src", "artifacts/reference")
FMU_SOURCES = ("DiscBrake7DOF.py", "fmi_slave.py", "vehicle/QuarterVehicle.py",
               "vehicle/quarter_vehicle.py", "discbrake7dof/__init__.py",
               "discbrake7dof/physics.py", "discbrake7dof/stepper.py",
               "discbrake7dof/interface.py", "discbrake7dof/stability.py")


def _builds_in_place() -> bool:
    """Can this environment's setuptools make a wheel (bdist_wheel) without build isolation?"""
    major, minor = (int(x) for x in setuptools.__version__.split(".")[:2])
    return importlib.util.find_spec("wheel") is not None or (major, minor) >= (70, 1)


def _snapshot(root: Path) -> dict:
    return {str(p.relative_to(root)): (p.stat().st_size, p.stat().st_mtime_ns)
            for p in sorted(root.rglob("*"))}


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """A wheel of the project, built from a clean copy of the checkout (so that neither
    a stale build/ folder gets in nor anything is written into the checkout)."""
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info")
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(REPO / name, src / name)
    for name in SOURCES:
        shutil.copytree(REPO / name, src / name, ignore=ignore)
    # without build isolation where the environment can (no download); else pip fetches
    # a build backend
    isolation = ["--no-build-isolation"] if _builds_in_place() else []
    cmd = [sys.executable, "-m", "pip", "wheel", "--no-deps", *isolation, "-q",
           "-w", str(tmp / "dist"), str(src)]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    (whl,) = (tmp / "dist").glob("discbrake7dof-*.whl")
    return whl


def test_wheel_ships_the_fmu_sources_reference_set_and_c_host(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    for name in FMU_SOURCES:
        assert f"harness/fmu_src/{name}" in names, name
    assert "harness/validation/tolerances.json" in names
    assert "harness/simulation/c_host/fmi2_cs_host.c" in names
    for f in sorted((REPO / "fmu_src" / "native").glob("*.c")):  # the native twin's C sources
        assert f"harness/fmu_src/native/{f.name}" in names, f
    cases = sorted(p for p in (REPO / "artifacts" / "reference").iterdir() if p.is_dir())
    assert len(cases) >= 5
    for case in cases:
        for f in case.iterdir():
            assert f"harness/reference/{case.name}/{f.name}" in names, f
    # every module of the harness (a subpackage left out of pyproject is caught here)
    for f in (REPO / "harness").rglob("*.py"):
        assert f"harness/{f.relative_to(REPO / 'harness').as_posix()}" in names, f
    assert not any(n.startswith(("tests/", "fmu_src/", "artifacts/")) for n in names)


def test_installed_package_runs_from_an_empty_folder(wheel, tmp_path):
    site = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(site)
    work = tmp_path / "work"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("DISCBRAKE_ARTIFACTS", "PYTHONHOME")}
    # the unpacked wheel shadows the editable install; no bytecode caches in the package
    env.update(PYTHONPATH=str(site), PYTHONDONTWRITEBYTECODE="1")
    before = _snapshot(site)

    probe = ("import json, harness, discbrake7dof; from harness import paths; "
             "from harness.validation.reference_set import list_cases; "
             "print(json.dumps([harness.__file__, discbrake7dof.__file__, str(paths.REPO), "
             "str(paths.FMU_SRC), str(paths.REFERENCE_DIR), str(paths.DEFAULT_FMU), list_cases()]))")
    proc = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, cwd=work,
                          env=env, timeout=120)
    assert proc.returncode == 0, proc.stderr
    h, core, repo, fmu_src, ref, default_fmu, cases = json.loads(proc.stdout)
    assert Path(h).is_relative_to(site) and Path(core).is_relative_to(site)
    assert repo == "None"
    assert Path(fmu_src) == site / "harness" / "fmu_src"
    assert Path(ref) == site / "harness" / "reference"
    assert Path(default_fmu) == work / "artifacts" / "DiscBrake7DOF.fmu"
    assert cases == sorted(p.name for p in (REPO / "artifacts" / "reference").iterdir() if p.is_dir())

    proc = subprocess.run([sys.executable, "-m", "harness", "run"], capture_output=True, text=True,
                          cwd=work, env=env, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert (work / "artifacts" / "DiscBrake7DOF.fmu").is_file()
    lines = proc.stdout.strip().splitlines()
    assert lines[0].startswith("brake: the paper's"), proc.stdout  # whose brake, first
    assert len(lines) == 4 and all("RMS a_y1(late)" in line for line in lines[1:]), proc.stdout
    from harness.building.native_build import unavailable_reason

    if unavailable_reason() is None:  # the native twin builds from the installed package too
        proc = subprocess.run([sys.executable, "-m", "harness.building", "brake", "--native"],
                              capture_output=True, text=True, cwd=work, env=env, timeout=300)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        assert (work / "artifacts" / "DiscBrake7DOF-native.fmu").is_file()
    assert _snapshot(site) == before  # nothing written into the installed package


# --------------------------------------------------------------------------- stale default builds

def _rewrite(fmu: Path, name: str, data: bytes) -> None:
    """Replace one member of an FMU archive (as an FMU built from older sources has it)."""
    import zipfile

    tmp = fmu.with_suffix(".tmp")
    with zipfile.ZipFile(fmu) as zin, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            zout.writestr(item.filename, data if item.filename == name else zin.read(item.filename))
    tmp.replace(fmu)


def test_a_default_build_from_older_sources_is_rebuilt(fmu_path, tmp_path, capsys):
    """The default FMU (artifacts/) is rebuilt, with a note, when the tool's sources changed
    since it was built (an upgrade); a current one is used as it is."""
    from fmpy import read_model_description

    from harness.building import pythonfmu as build

    default = tmp_path / "artifacts" / "DiscBrake7DOF.fmu"
    default.parent.mkdir()
    shutil.copy(fmu_path, default)
    guid = read_model_description(str(default)).guid
    assert build.stale("brake", default) is None
    assert build.ensure_fmu(default) == default
    assert read_model_description(str(default)).guid == guid  # current: not rebuilt
    assert "rebuilding" not in capsys.readouterr().err

    _rewrite(default, "resources/discbrake7dof/stepper.py", b"# an older stepper\n")
    assert build.stale("brake", default) == "discbrake7dof/stepper.py changed since it was built"
    build.ensure_fmu(default)
    assert "note: rebuilding" in capsys.readouterr().err
    assert read_model_description(str(default)).guid != guid
    assert build.stale("brake", default) is None


def test_a_default_build_missing_a_source_file_is_stale(fmu_path, tmp_path):
    import zipfile

    from harness.building import pythonfmu as build

    old = tmp_path / "old.fmu"
    with zipfile.ZipFile(fmu_path) as zin, zipfile.ZipFile(old, "w") as zout:
        for item in zin.infolist():
            if item.filename != "resources/discbrake7dof/stability.py":
                zout.writestr(item.filename, zin.read(item.filename))
    assert build.stale("brake", old) == "discbrake7dof/stability.py is not in it"
    (tmp_path / "junk.fmu").write_bytes(b"not a zip")
    assert "not a readable FMU" in build.stale("brake", tmp_path / "junk.fmu")
