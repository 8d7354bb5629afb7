"""The native twin's Windows binary (binaries/win64/DiscBrake7DOF.dll; FMI 3.0:
binaries/x86_64-windows/), cross-compiled with Debian's mingw-w64, run under wine.

* where x86_64-w64-mingw32-gcc is on PATH the FMU carries the DLL beside the linux binary; it
  needs only KERNEL32.dll and msvcrt.dll and exports the same FMI functions as the linux one;
  the description names both platforms;
* where it is not, the build says so in one line, still succeeds, carries the linux binary
  alone and its description does not claim win64;
* the same C host source, compiled for win64, runs the DLL under wine64 (a throw-away
  WINEPREFIX, a clean environment) at two operating points: the seven accelerations agree
  with the linux64 binary in the linux host to 1e-9 of max|a|, and a refused input still
  gives exit 1 with the FMU's reason.

Skipped, with the reason, where mingw-w64 or wine64 is missing.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np
import pytest

from discbrake7dof import physics
from harness.paths import REPO
from harness.building import native_build
from harness.simulation import importers, wine

NATIVE = native_build.unavailable_reason()
MINGW = None if native_build.cross_compiler() else f"no {native_build.MINGW} on PATH"
WINE = wine.unavailable_reason()
pytestmark = pytest.mark.skipif(NATIVE is not None, reason=f"native twin not buildable: {NATIVE}")
needs_mingw = pytest.mark.skipif(MINGW is not None, reason=f"win64 twin not buildable: {MINGW}")
needs_wine = pytest.mark.skipif(WINE is not None, reason=f"win64 twin not runnable here: {WINE}")

ACC = ["a_" + q for q in physics.COORDINATES]
OBJDUMP = shutil.which("x86_64-w64-mingw32-objdump")


def _build(out: Path, *extra: str, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(REPO / "build_fmu.py"), "--native", *extra, "--output",
                           str(out)], capture_output=True, text=True, cwd=REPO, env=env)


@pytest.fixture(scope="module")
def twin(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("win64") / "DiscBrake7DOF-native.fmu"
    proc = _build(out)
    assert proc.returncode == 0, proc.stderr
    assert (native_build.NO_MINGW in proc.stderr) == (MINGW is not None)  # the note iff no mingw
    return out


def _description(fmu: Path) -> str:
    with zipfile.ZipFile(fmu) as z:
        return ET.fromstring(z.read("modelDescription.xml")).get("description")


def _pe(dll: Path) -> tuple[set, set]:
    """(the DLLs it imports from, the names it exports) of a PE file, read by mingw's objdump."""
    out = subprocess.run([OBJDUMP, "-p", str(dll)], capture_output=True, text=True, check=True).stdout
    imports = {line.split(":", 1)[1].strip() for line in out.splitlines() if "DLL Name:" in line}
    exports, table = set(), False
    for line in out.splitlines():
        if line.startswith("[Ordinal/Name Pointer] Table"):
            table = True
        elif table and line.strip().startswith("["):
            exports.add(line.split("]", 1)[1].strip())
        elif table and not line.strip():
            break
    return imports, exports


def _elf_exports(so: Path) -> set:
    out = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True,
                         check=True).stdout
    return {line.split()[-1] for line in out.splitlines() if line.split()[-1].startswith("fmi")}


@needs_mingw
@pytest.mark.parametrize("version, linux, windows", [(2, "linux64", "win64"),
                                                     (3, "x86_64-linux", "x86_64-windows")])
def test_the_twin_carries_a_win64_dll_with_the_linux_binarys_fmi_functions(version, linux, windows, twin,
                                                                           tmp_path):
    if OBJDUMP is None or shutil.which("nm") is None:
        pytest.skip("no x86_64-w64-mingw32-objdump or nm to read the binaries")
    fmu = twin
    if version == 3:
        fmu = tmp_path / "DiscBrake7DOF-fmi3.fmu"
        proc = _build(fmu, "--fmi-version", "3")
        assert proc.returncode == 0, proc.stderr
    with zipfile.ZipFile(fmu) as z:
        names = z.namelist()
        z.extract(f"binaries/{windows}/DiscBrake7DOF.dll", tmp_path)
        z.extract(f"binaries/{linux}/DiscBrake7DOF.so", tmp_path)
    assert sorted(n for n in names if n.startswith("binaries/")) == [
        f"binaries/{linux}/DiscBrake7DOF.so", f"binaries/{windows}/DiscBrake7DOF.dll"]
    imports, exports = _pe(tmp_path / "binaries" / windows / "DiscBrake7DOF.dll")
    assert imports == {"KERNEL32.dll", "msvcrt.dll"}  # the C runtime (libm is in it), nothing else
    so_exports = _elf_exports(tmp_path / "binaries" / linux / "DiscBrake7DOF.so")
    assert len(so_exports) > 20 and f"fmi{version}DoStep" in so_exports
    assert {e for e in exports if e.startswith("fmi")} == so_exports
    assert f"binaries: {linux}, {windows}]" in _description(fmu)


def test_without_mingw_the_build_says_so_in_one_line_and_ships_linux_only(tmp_path):
    """PATH holds only what the linux build needs (gcc and its assembler and linker)."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    for tool in ("gcc", "cc", "as", "ld"):
        found = shutil.which(tool)
        if found:
            os.symlink(found, bin_dir / tool)
    env = {"PATH": str(bin_dir), "HOME": str(tmp_path), "TMPDIR": str(tmp_path)}
    out = tmp_path / "linux-only.fmu"
    proc = _build(out, env=env)
    assert proc.returncode == 0, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert lines == [native_build.NO_MINGW]
    with zipfile.ZipFile(out) as z:
        binaries = sorted(n for n in z.namelist() if n.startswith("binaries/"))
    assert binaries == ["binaries/linux64/DiscBrake7DOF.so"]
    assert "win64" not in _description(out) and "binaries: linux64]" in _description(out)


@pytest.fixture(scope="module")
def prefix():
    t0 = time.perf_counter()
    with wine.Prefix() as p:
        print(f"\nwine prefix booted in {p.boot_seconds:.1f} s")
        yield p
    print(f"wine prefix used and removed in {time.perf_counter() - t0:.1f} s")


@needs_mingw
@needs_wine
@pytest.mark.parametrize("F, rpm", [(1000.0, 150.0), (500.0, 15.0)])
def test_win64_dll_under_wine_agrees_with_the_linux64_binary(F, rpm, twin, prefix, tmp_path):
    sv = {"brake_pressure": F / physics.DEFAULT.A_piston, "disc_speed": rpm * physics.RPM}
    t0 = time.perf_counter()
    win = wine.run_c_host(prefix, twin, sv, 0.3, 1e-4, outputs=ACC + ["Ff1"], workdir=tmp_path / "win")
    t_win = time.perf_counter() - t0
    lin = importers.run_c_host(twin, sv, 0.3, 1e-4, outputs=ACC + ["Ff1"], workdir=tmp_path / "linux",
                               env={})
    assert len(win) == len(lin) == 3001
    assert np.array_equal(win["time"], lin["time"])
    peak = max(float(np.max(np.abs(lin[n]))) for n in ACC)
    assert peak > 1.0  # the brake is loaded: the accelerations are not all zero
    err = max(float(np.max(np.abs(win[n] - lin[n]))) for n in ACC) / peak
    assert err <= 1e-9
    ff = float(np.max(np.abs(lin["Ff1"])))
    assert float(np.max(np.abs(win["Ff1"] - lin["Ff1"]))) <= 1e-9 * ff  # the friction force too
    print(f"F = {F} N, {rpm} rpm: win64 under wine vs linux64, max|da| / max|a| = {err:.3g} "
          f"(max|a| {peak:.4g} m/s^2; wine run {t_win:.2f} s)")


@needs_mingw
@needs_wine
def test_win64_dll_under_wine_refuses_a_bad_input_with_its_reason(twin, prefix, tmp_path):
    sv = {"brake_pressure": float("nan"), "disc_speed": 15.0}  # "nan" on the command line
    with pytest.raises(RuntimeError) as info:
        wine.run_c_host(prefix, twin, sv, 0.01, 1e-3, outputs=["a_y1"], workdir=tmp_path)
    assert "exit 1" in str(info.value)
    assert "brake_pressure must be finite" in str(info.value)
