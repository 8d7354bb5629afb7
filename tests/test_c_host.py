"""The FMU in a C host (harness/simulation/c_host/fmi2_cs_host.c, compiled with the FMI
headers fmpy ships).

A pythonfmu FMU runs inside the host's Python, so the C host gets libpython preloaded
(harness.simulation.importers.c_host_environment). The FMU's run-time code is standard-library
only, so the host exits cleanly: run_c_host raises unless the exit code is 0.
"""
from __future__ import annotations

import numpy as np
import pytest

from harness.simulation import importers
from harness.simulation.fmu import operating_point_start_values
from discbrake7dof.physics import DEFAULT  # the paper's brake, passed explicitly

OUTPUTS = ["a_y1", "a_y2", "a_yc", "a_x1", "y1", "yc", "x1", "Ff1", "brake_torque"]


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    try:
        return importers.compile_c_host(tmp_path_factory.mktemp("c_host") / "host")
    except FileNotFoundError as exc:  # no C compiler on this machine
        pytest.skip(str(exc))


@pytest.mark.parametrize("F, rpm", [(1000.0, 150.0), (500.0, 15.0)])
def test_c_host_runs_the_fmu_exits_0_and_matches_fmpy(host, fmu_path, runner, tmp_path, F, rpm):
    sv = operating_point_start_values(F=F, rpm=rpm, p=DEFAULT)
    c = importers.run_c_host(fmu_path, sv, 0.3, 1e-4, outputs=OUTPUTS, host=host, workdir=tmp_path)
    ref = runner.run(sv, stop_time=0.3, output_interval=1e-4, outputs=OUTPUTS)
    assert len(c) == len(ref)
    assert np.allclose(c["time"], ref["time"], rtol=0, atol=1e-12)
    for name in OUTPUTS:
        assert np.allclose(c[name], ref[name], rtol=1e-12, atol=1e-12 * abs(ref[name]).max()), name


def test_c_host_gets_an_error_status_and_the_reason_for_a_bad_input(host, fmu_path, tmp_path):
    sv = operating_point_start_values(F=500.0, rpm=15.0, p=DEFAULT)
    sv["brake_pressure"] = float("nan")
    with pytest.raises(RuntimeError) as info:
        importers.run_c_host(fmu_path, sv, 0.01, 1e-3, outputs=["a_y1"], host=host, workdir=tmp_path)
    text = str(info.value)
    assert "exit 1" in text  # the host saw the error status and stopped: no crash
    assert "brake_pressure must be finite" in text
