"""The FMU in a C host (tests/c_host/host.c, compiled with gcc against fmpy's FMI headers).

A pythonfmu FMU runs inside the host's Python, so a C host needs libpython preloaded.
The FMU's run-time code is standard-library only, so the host exits cleanly (rc 0).
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sysconfig
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description

from harness.fmu import operating_point_start_values

HERE = Path(__file__).resolve().parent
OUTPUTS = ["a_y1", "a_y2", "a_yc", "a_x1", "y1", "yc", "x1", "Ff1", "brake_torque"]


def libpython() -> Path:
    lib = Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("INSTSONAME")
    if not lib.exists():
        pytest.skip(f"no shared libpython at {lib} (this Python is statically linked)")
    return lib


@pytest.fixture(scope="module")
def host(tmp_path_factory) -> Path:
    if shutil.which("gcc") is None:
        pytest.skip("gcc is not installed")
    import fmpy

    include = Path(fmpy.__file__).parent / "c-code"
    exe = tmp_path_factory.mktemp("c_host") / "host"
    subprocess.run(["gcc", "-O1", "-Wall", "-Werror", f"-I{include}", "-o", str(exe),
                    str(HERE / "c_host" / "host.c"), "-ldl"], check=True)
    return exe


@pytest.mark.parametrize("F, rpm", [(1000.0, 150.0), (500.0, 15.0)])
def test_c_host_runs_the_fmu_exits_0_and_matches_fmpy(host, fmu_path, runner, tmp_path, F, rpm):
    md = read_model_description(str(fmu_path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzip = Path(extract(str(fmu_path), unzipdir=str(tmp_path / "fmu")))
    so = unzip / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    sv = operating_point_start_values(F=F, rpm=rpm)
    stop, dt = 0.3, 1e-4
    env = dict(os.environ, LD_PRELOAD=str(libpython()))
    proc = subprocess.run(
        [str(host), str(so), (unzip / "resources").as_uri(), md.guid, str(stop), str(dt),
         str(vr["brake_pressure"]), repr(sv["brake_pressure"]), str(vr["disc_speed"]),
         repr(sv["disc_speed"]), *[str(vr[n]) for n in OUTPUTS]],
        capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    c_rows = np.loadtxt(proc.stdout.splitlines(), delimiter=",")
    ref = runner.run(sv, stop_time=stop, output_interval=dt, outputs=OUTPUTS)
    assert c_rows.shape == (len(ref), 1 + len(OUTPUTS))
    assert np.allclose(c_rows[:, 0], ref["time"], rtol=0, atol=1e-12)
    for k, name in enumerate(OUTPUTS, start=1):
        assert np.allclose(c_rows[:, k], ref[name], rtol=1e-9, atol=1e-12 * abs(ref[name]).max()), name


def test_c_host_reports_a_bad_input_as_an_fmi_error(host, fmu_path, tmp_path):
    md = read_model_description(str(fmu_path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzip = Path(extract(str(fmu_path), unzipdir=str(tmp_path / "fmu")))
    so = unzip / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    env = dict(os.environ, LD_PRELOAD=str(libpython()))
    proc = subprocess.run(
        [str(host), str(so), (unzip / "resources").as_uri(), md.guid, "0.01", "1e-3",
         str(vr["brake_pressure"]), "nan", str(vr["disc_speed"]), "10", str(vr["a_y1"])],
        capture_output=True, text=True, env=env, timeout=60)
    assert proc.returncode == 1  # the host saw an error status and stopped; it did not crash
    assert "fmi2SetReal" in proc.stderr and "brake_pressure must be finite" in proc.stderr
