"""The twin's Model Exchange interface in importers that are not fmpy (issue 26), in a bare
environment (env -i), against fmpy's ME run of the same case (harness.simulation.importers,
benchmarks/me_importers.py):

* fmi4c (robbr48/fmi4c, through benchmarks/fmi4c_me_driver.c): FMI 2.0 and FMI 3.0 ME;
* OMSimulator v2.1.3 (a strongly coupled system with its own CVODE): FMI 2.0 ME.

They run when DISCBRAKE_FMI4C names a built fmi4c tree (include/, build/libfmi4c.so) and
DISCBRAKE_OMSIMULATOR the OMSimulator binary, in its install layout (bin/OMSimulator beside
share/OMSimulator/schema: then it validates the modelDescription against the FMI 2.0 schema);
CI has neither, so they skip there, saying which variable is missing. The versions tested:
docs/hosting.md, "Model Exchange in OMSimulator and fmi4c".

On each of the paper's three cases the other importer's result must be fmpy's within validate's
nrmse tolerance over validate's window and within the same tolerance over the whole 3 s, with
the same events (at most 2 apart); the comparison must tell a wrong case apart (the other
importer's 150 rpm / 1000 N run against fmpy's 15 rpm / 500 N is far outside the tolerance).
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np
import pytest

from harness.simulation import importers

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "benchmarks"))

import me_importers  # noqa: E402

STOP, DT = 3.0, 1e-3


def _tool(variable: str, what: str) -> str:
    path = os.environ.get(variable)
    if not path:
        pytest.skip(f"{variable} is not set: it names {what} (not installed in CI; "
                    "docs/hosting.md names the versions tested)")
    if not Path(path).exists():
        pytest.fail(f"{variable}={path}: no such file or folder")
    return path


@pytest.fixture(scope="module")
def nrmse_limit() -> float:
    from harness.validation.validate import load_tolerances

    return load_tolerances()["nrmse"]["max"]


@pytest.fixture(scope="module")
def fmpy_runs() -> dict:
    return {}


# session scope, so that a missing tool skips before the session's FMU builds run
@pytest.fixture(scope="session")
def fmi4c_driver(tmp_path_factory) -> Path:
    tree = _tool("DISCBRAKE_FMI4C", "a built fmi4c tree")
    return importers.compile_fmi4c_driver(tree, tmp_path_factory.mktemp("fmi4c") / "fmi4c_me_driver")


@pytest.fixture(scope="session")
def omsimulator() -> str:
    return _tool("DISCBRAKE_OMSIMULATOR", "the OMSimulator binary (v2.1.3)")


def _check(fmu, importer, run, fmpy_runs, limit):
    rows = [me_importers.compare_case(fmu, importer, case, run, STOP, DT, fmpy_runs)
            for case in me_importers.CASES]
    for row in rows:
        assert max(row["nrmse_validate"].values()) <= limit, row
        assert max(row["nrmse_all"].values()) <= limit, row
        assert abs(row["events"] - row["fmpy_events"]) <= 2, row
    events = {row["case"]: row["events"] for row in rows}
    assert events["paper_150rpm_500N"] == 0  # stable: the linings slide throughout
    assert events["paper_150rpm_1000N"] > 100 and events["paper_15rpm_500N"] > 100  # stick-slip
    # the measure tells a wrong case apart: this importer's 150 rpm / 1000 N against fmpy's
    # 15 rpm / 500 N
    wrong = me_importers.compare_case(fmu, importer, me_importers.CASES[1], run, STOP, DT,
                                      {(str(fmu), "paper_150rpm_1000N", STOP, DT):
                                       fmpy_runs[(str(fmu), "paper_15rpm_500N", STOP, DT)]})
    assert min(wrong["nrmse_validate"].values()) > 10 * limit
    return rows


@pytest.mark.parametrize("version", [2, 3], ids=["fmi2", "fmi3"])
def test_fmi4c_runs_the_twins_model_exchange_like_fmpy(version, fmi4c_driver, native_fmu, fmi3_fmu,
                                                      fmpy_runs, nrmse_limit):
    """Measured (RK4 at 1e-5 s): nrmse <= 4.2e-5 over 3 s, the events fmpy's (0, 196, 334),
    FMI 2.0 and 3.0 alike."""
    fmu = native_fmu if version == 2 else fmi3_fmu

    def run(fmu, sv, T, dt):
        return importers.run_fmi4c_me(fmu, sv, T, dt, fmi4c_driver)

    rows = _check(fmu, "fmi4c", run, fmpy_runs, nrmse_limit)
    assert all(row["events"] == row["fmpy_events"] for row in rows)


@pytest.mark.parametrize("version", [2, 3], ids=["fmi2", "fmi3"])
def test_fmi4c_runs_the_twins_model_exchange_clean_under_valgrind(version, fmi4c_driver, native_fmu,
                                                                 fmi3_fmu, tmp_path):
    """fmi4c's import (unzip, modelDescription, library) and the twin's ME through 8 events
    (15 rpm / 1000 N, 0.05 s) in env -i under valgrind memcheck: no error, no definite or indirect
    leak."""
    from memcheck import memcheck

    fmu = native_fmu if version == 2 else fmi3_fmu
    sv = me_importers.start_values(fmu, 1000.0, 15.0)
    proc = memcheck([str(fmi4c_driver), str(fmu), "0.05", "1e-3", "1e-5",
                     *importers._start_arguments(sv), "--", "y1", "a_y1"])
    assert "events 8 " in proc.stderr


def test_omsimulator_runs_the_twins_model_exchange_like_fmpy(omsimulator, native_fmu, fmpy_runs,
                                                            nrmse_limit):
    """OMSimulator's own CVODE (rtol 1e-9, its SC steps the 1 ms output grid). Measured: nrmse
    <= 1.4e-5 over 3 s, the events fmpy's (0, 196, 334)."""
    oms = omsimulator

    def run(fmu, sv, T, dt):
        return importers.run_omsimulator_me(fmu, sv, T, dt, oms)

    rows = _check(native_fmu, "OMSimulator", run, fmpy_runs, nrmse_limit)
    # no warning: with the binary in its install layout OMSimulator also validates the
    # modelDescription against the FMI 2.0 schema (XercesValidator)
    assert all(row["stats"]["warnings"] == 0 for row in rows), [row["stats"] for row in rows]


def test_results_with_event_rows_are_put_on_the_grid_by_their_limits():
    """An event is two rows at one time: at that time the right limit; between rows a linear
    interpolation that uses the left limit of the next event, not its right limit."""
    t = np.array([0.0, 0.4, 1.0, 1.0, 2.0])
    y = np.array([0.0, 0.4, 1.0, 5.0, 6.0])
    grid = np.array([0.0, 0.7, 1.0, 1.5, 2.0])
    assert np.allclose(importers.on_grid(t, {"y": y}, grid)["y"], [0.0, 0.7, 5.0, 5.5, 6.0])
    assert importers.repeated_times(t) == 1
    with pytest.raises(Exception, match="spans"):
        importers.on_grid(t, {"y": y}, np.array([0.0, 2.5]))


def test_the_importers_refuse_what_they_cannot_run(fmi3_fmu, tmp_path):
    """OMSimulator imports FMI 2.0 ME only: an FMI 3.0 FMU is refused before it runs (UsageError,
    no binary needed); a folder that is not a built fmi4c tree is refused by name."""
    from harness.errors import UsageError

    with pytest.raises(UsageError, match="FMI 2.0 only"):
        importers.run_omsimulator_me(fmi3_fmu, {}, 0.1, 1e-3, tmp_path / "no-OMSimulator")
    with pytest.raises(UsageError, match="not a built fmi4c tree"):
        importers.compile_fmi4c_driver(tmp_path, tmp_path / "driver")
