"""The SSP the harness writes can carry a brake parameter set (.ssv, SSP 1.0 binding)."""
from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pytest

from harness.errors import UsageError
from harness.parameter_sets import write_ssv
from harness.simulation import closed_loop, cosim, ssp

MY_BRAKE = {"m2": 0.45, "k2": 8.0e5, "mu_c": 0.30}
STOP, STEP = 0.3, 1e-4


@pytest.fixture(scope="module")
def archives(fmu_path, vehicle_fmu, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("ssp_par")
    ssv = write_ssv(MY_BRAKE, tmp / "my_brake.ssv")
    bound = ssp.write_ssp(fmu_path, vehicle_fmu, tmp / "bound.ssp", stop_time=STOP, step=STEP,
                          parameter_set=ssv)
    plain = ssp.write_ssp(fmu_path, vehicle_fmu, tmp / "plain.ssp", stop_time=STOP, step=STEP)
    return bound, plain


def test_the_bound_ssp_is_valid_and_carries_the_set(archives):
    bound, plain = archives
    assert ssp.validate_ssp(bound) == []
    assert ssp.bound_brake_parameters(bound) == MY_BRAKE
    assert ssp.bound_brake_parameters(plain) == {}
    with zipfile.ZipFile(bound) as z:
        ssd = z.read("SystemStructure.ssd").decode()
    assert f'source="{ssp.BRAKE_SSV}"' in ssd and "ssd:ParameterBinding" in ssd


def test_the_bound_brake_runs_in_fmpy_as_in_the_master(archives, fmu_path, vehicle_fmu):
    bound, plain = archives
    a = ssp.simulate_with_fmpy(bound, stop_time=STOP, step=STEP)
    b = ssp.simulate_with_fmpy(plain, stop_time=STOP, step=STEP)
    assert not np.array_equal(a["a_y1"], b["a_y1"])
    master = cosim.run_closed_loop(fmu_path, vehicle_fmu, stop_time=STOP, step=STEP,
                                   brake_start=MY_BRAKE)
    n = int(round(STOP / STEP))
    col = closed_loop.COLUMNS["a_y1"]
    # fmpy's row k holds the values at (k + 1) h (see closed_loop.run_three_ways)
    assert np.array_equal(a["a_y1"][:n], master[col][1:n + 1])


def test_a_bad_set_is_refused_before_an_archive_is_written(fmu_path, vehicle_fmu, tmp_path):
    bad = tmp_path / "bad.ssv"
    write_ssv({"m2": 0.45}, bad)
    bad.write_text(bad.read_text().replace('name="m2"', 'name="m9"'))
    with pytest.raises(UsageError, match="unknown parameter 'm9'"):
        ssp.write_ssp(fmu_path, vehicle_fmu, tmp_path / "x.ssp", parameter_set=bad)
    assert not (tmp_path / "x.ssp").exists()


def test_vehicle_runs_a_brake_of_one_s_own_the_same_in_every_host(vehicle_fmu, tmp_path):
    """--set on the vehicle verb bakes the brake, so master, container and SSP agree."""
    import subprocess
    import sys

    out = tmp_path / "veh"
    out.mkdir()
    proc = subprocess.run([sys.executable, "-m", "harness", "vehicle", "--vehicle-fmu",
                           str(vehicle_fmu), "--stop-time", "0.2", "--set", "m2=0.45",
                           "--output-dir", str(out), "--no-progress"],
                          capture_output=True, text=True, env=_env(tmp_path))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "baked into" in proc.stdout
    assert "container vs master: worst relative difference 0" in proc.stdout
    assert (out / "DiscBrake7DOF_parameters.fmu").is_file()
    import json  # the manifest lists the baked brake (at its final path) beside the vehicle

    fmus = json.loads((out / ".discbrake-result.json").read_text())["fmus"]
    assert sorted(f["path"] for f in fmus) == sorted([str(out / "DiscBrake7DOF_parameters.fmu"),
                                                      str(Path(vehicle_fmu).absolute())]), fmus


def test_vehicle_refuses_a_set_for_a_given_build(fmu_path, vehicle_fmu, tmp_path, capsys):
    from harness.cli import main

    assert main(["vehicle", "--fmu", str(fmu_path), "--vehicle-fmu", str(vehicle_fmu),
                 "--set", "m2=0.45", "--output-dir", str(tmp_path / "o")]) == 2
    assert "bake the set into that build" in capsys.readouterr().err


def _env(tmp_path):
    import os

    return {**os.environ, "DISCBRAKE_ARTIFACTS": str(tmp_path / "artifacts")}
