"""Shared fixtures: one fresh FMU build per test session, in its own folder.

The build runs in a subprocess: a process that already ran an FMU with the same
module name keeps running the old code.
"""
from __future__ import annotations

import os
import shutil
import signal
import sys
import tempfile
import threading
from pathlib import Path

import pytest

# Everything the session and its child processes put in the temporary folder (extracted FMUs,
# worker scratch folders, Dask's dask-scratch-space, C hosts' builds) goes to one folder of
# its own, removed when the session ends: a test run leaves nothing behind in TMPDIR.
_SESSION_TMP = tempfile.mkdtemp(prefix="discbrake_tests_")
_SESSION_PID = os.getpid()  # processes forked from this one (mutmut's) leave it to the creator
_OUTER_TMP = (os.environ.get("TMPDIR"), tempfile.tempdir)  # put back at the end (pytest.main
os.environ["TMPDIR"] = _SESSION_TMP                        # in a process that goes on: mutmut)
tempfile.tempdir = _SESSION_TMP

# The interrupt tests (test_engine.py, test_interrupts.py) press Ctrl-C as a terminal does. A
# pytest started in the background by a non-interactive shell (`cmd &`, some CI runners,
# nohup) inherits SIGINT ignored, Python then keeps it ignored, and so does every verb it
# starts: the Ctrl-C was lost (test_interrupt_terminates_the_workers: no KeyboardInterrupt;
# test_ctrl_c_while_workers_start: the run went on to exit 0). The session takes the
# disposition a terminal-started Python has; verbs started from it get SIGINT at its default.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN and \
        threading.current_thread() is threading.main_thread():
    signal.signal(signal.SIGINT, signal.default_int_handler)


#: modules whose FMU-free tests belong to the fast `core` tier (pytest -m core; mutmut runs
#: it, see docs/mutation.md); new core test files mark themselves with pytestmark instead
_CORE_MODULES = {"test_physics.py", "test_live_stability.py"}
#: fixtures that build or run an FMU: their tests are marked "fmu" (the mutation suites run
#: "-m 'not fmu'"); user_fmu is test_brake_object.py's, a file of the design suite
_FMU_FIXTURES = {"fmu_path", "vehicle_fmu", "runner", "baked_fmu", "native_fmu", "native_runner", "fmi3_fmu",
                 "user_fmu"}


def pytest_collection_modifyitems(config, items):
    for item in items:
        uses_fmu = bool(_FMU_FIXTURES & set(getattr(item, "fixturenames", ())))
        if item.path.name in _CORE_MODULES and not uses_fmu:
            item.add_marker(pytest.mark.core)
        if uses_fmu:
            item.add_marker(pytest.mark.fmu)


@pytest.fixture(scope="session")
def fmu_path(tmp_path_factory) -> Path:
    """A freshly built DiscBrake7DOF.fmu (built once per session)."""
    from harness.building.pythonfmu import run_builder

    return run_builder("build_fmu.py", tmp_path_factory.mktemp("fmu") / "DiscBrake7DOF.fmu")


@pytest.fixture(scope="session")
def vehicle_fmu(tmp_path_factory) -> Path:
    """A freshly built QuarterVehicle.fmu (in a subprocess, like the brake FMU)."""
    from harness.building.pythonfmu import run_builder

    return run_builder("build_vehicle_fmu.py", tmp_path_factory.mktemp("vehicle") / "QuarterVehicle.fmu")


def _build_twin(tmp_path_factory, name: str, *flags: str) -> Path:
    """build_fmu.py --native [flags] in a fresh process, into a folder of the session's; no C
    compiler: the test skips."""
    import subprocess

    from harness.building import native_build

    reason = native_build.unavailable_reason()
    if reason:
        pytest.skip(f"native twin not buildable: {reason}")
    out = tmp_path_factory.mktemp("native") / name
    proc = subprocess.run([sys.executable, str(Path(__file__).resolve().parents[1] / "build_fmu.py"),
                           "--native", *flags, "--output", str(out)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return out


@pytest.fixture(scope="session")
def native_fmu(tmp_path_factory) -> Path:
    """The native twin (FMI 2.0 Co-Simulation and Model Exchange), built once per session."""
    return _build_twin(tmp_path_factory, "DiscBrake7DOF-native.fmu")


@pytest.fixture(scope="session")
def fmi3_fmu(tmp_path_factory) -> Path:
    """The twin's FMI 3.0 build (Co-Simulation and Model Exchange), built once per session."""
    return _build_twin(tmp_path_factory, "DiscBrake7DOF-fmi3.fmu", "--fmi-version", "3")


@pytest.fixture(scope="session")
def runner(fmu_path):
    """One FMURunner (extracted FMU + instance) shared by a session's tests."""
    from harness.simulation.fmu import FMURunner

    r = FMURunner(fmu_path)
    yield r
    r.close()


# pythonfmu 0.7.0's export library runs a destructor at process exit that reads freed
# memory (NTNU-IHB/PythonFMU#229); after all tests passed, the pytest process can abort
# with "free(): corrupted ..." (rc 134). End the session with os._exit and the session's
# own exit status instead, after pytest has printed its summary.
_EXIT_STATUS = {}


def pytest_sessionfinish(session, exitstatus):
    _EXIT_STATUS["code"] = int(exitstatus)


def pytest_unconfigure(config):
    if os.getpid() == _SESSION_PID:
        shutil.rmtree(_SESSION_TMP, ignore_errors=True)
        if _OUTER_TMP[0] is None:
            os.environ.pop("TMPDIR", None)
        else:
            os.environ["TMPDIR"] = _OUTER_TMP[0]
        tempfile.tempdir = _OUTER_TMP[1]
    if "code" in _EXIT_STATUS and "fmpy" in sys.modules and not os.environ.get("DISCBRAKE_NORMAL_EXIT"):
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(_EXIT_STATUS["code"])
