"""An FMU that cannot be loaded or instantiated on this platform is unusable input (exit 2, one
line naming the FMU and what is wrong), never an internal error (exit 3, fmpy's plain
"Cannot find shared library ...") nor a crash of the whole process (SIGSEGV: pythonfmu's
wrapper when the slave module it imports is not in the FMU's resources/). A failure that is
not the FMU's binary stays an internal error."""
from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from harness.cli import main
from harness.errors import UsageError

ROOT = Path(__file__).resolve().parents[1]
HISTORY = ["history", "--force", "1000", "--rpm", "150", "--stop-time", "0.1",
           "--output-interval", "1e-3"]


def _copy(src: Path, dst: Path, drop=lambda name: False, replace=None) -> Path:
    """src's archive without the members `drop` names, with replace {member: bytes} applied
    (a member of replace not in src is added)."""
    replace = dict(replace or {})
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            if drop(item.filename):
                continue
            zout.writestr(item, replace.pop(item.filename, None) or zin.read(item))
        for name, data in replace.items():
            zout.writestr(name, data)
    return dst


@pytest.fixture(scope="module")
def broken(native_fmu, fmu_path, tmp_path_factory) -> dict:
    d = tmp_path_factory.mktemp("broken")
    return {
        # only the twin's modelDescription.xml: no binary at all
        "nobin": _copy(native_fmu, d / "nobin.fmu", drop=lambda n: n != "modelDescription.xml"),
        # the twin with garbage for its linux64 binary
        "badso": _copy(native_fmu, d / "badso.fmu",
                       replace={"binaries/linux64/DiscBrake7DOF.so": os.urandom(4096)}),
        # the pythonfmu build without its resources/ folder
        "nores": _copy(fmu_path, d / "nores.fmu", drop=lambda n: n.startswith("resources/")),
        "noslave": _copy(fmu_path, d / "noslave.fmu",
                         drop=lambda n: n == "resources/DiscBrake7DOF.py"),
        "emptyname": _copy(fmu_path, d / "emptyname.fmu",
                           replace={"resources/slavemodule.txt": b"\n"}),
        "wrongname": _copy(fmu_path, d / "wrongname.fmu",
                           replace={"resources/slavemodule.txt": b"Nope"}),
    }


def _cli(args, tmpdir: Path, cwd: Path):
    """The CLI in a fresh process (a crash must fail the test, not end pytest), with its own
    TMPDIR."""
    env = {**os.environ, "TMPDIR": str(tmpdir), "PYTHONDONTWRITEBYTECODE": "1"}
    return subprocess.run([sys.executable, "-m", "harness", *args], capture_output=True,
                          text=True, timeout=600, env=env, cwd=cwd)


@pytest.mark.parametrize("which, why", [
    ("nobin", "it has no binary for this platform (binaries/linux64/DiscBrake7DOF.so is not in it"),
    ("badso", "its binary for this platform will not load (binaries/linux64/DiscBrake7DOF.so:"),
])
@pytest.mark.parametrize("verb", [["run"], HISTORY, ["cross-check", "--no-native"]])
def test_an_fmu_whose_binary_is_missing_or_will_not_load_is_unusable_input(
        which, why, verb, broken, tmp_path, capsys):
    """It was exit 3: 'internal error: Exception: Cannot find shared library /tmp/...'."""
    fmu = broken[which]
    out = tmp_path / "out"
    extra = [] if verb == ["run"] else ["--output-dir", str(out)]
    cwd = os.getcwd()
    assert main([*verb, "--fmu", str(fmu), *extra]) == 2
    err = capsys.readouterr().err
    assert f"the FMU {fmu} cannot be run here: {why}" in err, err
    assert "internal error" not in err and len([ln for ln in err.splitlines() if ln]) == 1, err
    assert os.getcwd() == cwd  # fmpy's failed load left the process in the binary's folder
    assert not out.exists()


def test_a_load_failure_restores_the_folder_and_removes_the_extracted_fmu(broken, tmp_path):
    from harness.simulation import fmu as fmu_mod

    cwd = os.getcwd()
    before = set(fmu_mod._EXTRACTED)   # other tests' runners of this process stay open
    with pytest.raises(UsageError, match="will not load"):
        fmu_mod.FMURunner(broken["badso"])
    assert os.getcwd() == cwd
    assert set(fmu_mod._EXTRACTED) == before          # the failed load's folder is gone
    assert all(os.path.isdir(p) for p in before)


def test_a_verb_that_only_reads_the_brake_still_takes_an_fmu_without_binaries(broken, tmp_path):
    """modes analyses the brake of the build's start values: no binary needed."""
    assert main(["modes", "--force", "1000", "--rpm", "150", "--fmu", str(broken["nobin"]),
                 "--output-dir", str(tmp_path / "m")]) == 0


def test_validate_records_the_failed_load_as_failed_cases(broken, tmp_path, capsys):
    """validate runs the FMU in worker processes: the cases fail (exit 1), as they did."""
    out = tmp_path / "v"
    assert main(["validate", "--fmu", str(broken["nobin"]), "--output-dir", str(out)]) == 1
    text = (out / "validation.json").read_text()
    assert "has no binary for this platform" in text and "Cannot find shared library" not in text


def test_any_other_failure_of_the_fmus_set_up_stays_an_internal_error(broken, native_fmu,
                                                                      monkeypatch, capsys):
    import fmpy.fmi2

    def boom(self, **kwargs):
        raise Exception("something else went wrong")
    monkeypatch.setattr(fmpy.fmi2.FMU2Slave, "__init__", boom)
    assert main(["run", "--fmu", str(native_fmu)]) == 3
    assert "internal error: Exception: something else went wrong" in capsys.readouterr().err


@pytest.mark.parametrize("which, missing", [
    ("nores", "without resources/slavemodule.txt (the archive has no resources/ folder)"),
    ("noslave", "without resources/DiscBrake7DOF.py, the slave module its "
                "resources/slavemodule.txt names"),
    ("emptyname", "whose resources/slavemodule.txt is empty"),
    ("wrongname", "without resources/Nope.py"),
])
def test_a_pythonfmu_build_without_its_slave_module_is_refused_not_a_crash(which, missing,
                                                                           broken, tmp_path):
    """It was rc -11 (SIGSEGV in pythonfmu's wrapper at fmi2Instantiate), no message, and the
    staging folder and the extracted FMU left behind."""
    fmu = broken[which]
    tmpdir = tmp_path / "tmp"
    tmpdir.mkdir()
    (tmp_path / "out").mkdir()
    proc = _cli([*HISTORY, "--fmu", str(fmu), "--output-dir", str(tmp_path / "out" / "odd")],
                tmpdir, tmp_path)
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    assert f"the FMU {fmu} cannot be run: it is a pythonfmu build {missing}" in proc.stderr
    assert "pythonfmu cannot instantiate it" in proc.stderr
    assert not list((tmp_path / "out").iterdir())  # no out/.odd.partial-* staging folder
    assert not list(tmpdir.iterdir())


@pytest.mark.parametrize("verb", [["run"], ["stability", "--time-domain", "--forces", "1000",
                                            "--speeds", "150", "--stop-time", "0.8"]])
def test_other_verbs_refuse_the_pythonfmu_build_without_resources(verb, broken, tmp_path):
    tmpdir = tmp_path / "tmp"
    tmpdir.mkdir()
    extra = [] if verb == ["run"] else ["--output-dir", str(tmp_path / "out")]
    proc = _cli([*verb, "--fmu", str(broken["nores"]), *extra], tmpdir, tmp_path)
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    assert "is a pythonfmu build without resources/slavemodule.txt" in proc.stderr
    assert not list(tmpdir.iterdir())
