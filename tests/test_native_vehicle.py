"""The native C quarter vehicle (build_vehicle_fmu.py --native, harness.building.native_vehicle).

* its modelDescription carries the pythonfmu vehicle's variables (names, value references,
  causalities, variabilities, units, starts, bounds, descriptions), with its own GUID and no
  execution tool; its library needs only libc and libm;
* its step equations are hand-written in C (they cannot be generated from quarter_vehicle.py):
  they are checked here against QuarterVehicleModel and the pythonfmu FMU over runs with a
  varying brake torque and driver pressure, through the pressure lag and the stop, to 1e-12
  relative (measured: 0, bit for bit);
* bad input is refused with fmi2Error and the pythonfmu vehicle's logged reason;
* ``discbrake vehicle --brake native --vehicle native``: master, container and SSP agree;
  the master's closed loop with both native FMUs equals that with the pythonfmu vehicle;
* with an OMSimulator on PATH (or $OMSIMULATOR), the all-native SSP runs under a bare
  ``env -i`` and matches the harness master's Gauss-Seidel run.

Skipped, with the reason, where there is no C compiler.
"""
from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np
import pytest

from harness.paths import FMU_SRC, REPO
from refusals import check_refusals, instance, refused as _refused
from harness.building import native_build, native_vehicle

REASON = native_build.unavailable_reason()
pytestmark = pytest.mark.skipif(REASON is not None, reason=f"native vehicle not buildable: {REASON}")

REAL_OUTPUTS = ("disc_speed", "brake_pressure", "vehicle_speed", "distance", "deceleration",
                "tyre_force", "adhesion_utilization")


def _qv():
    from harness.building.description import load_sources as _load

    return _load(FMU_SRC / "vehicle" / "quarter_vehicle.py")


@pytest.fixture(scope="module")
def native_vehicle_fmu(tmp_path_factory) -> Path:
    """The native vehicle built by the command line, in a fresh process."""
    out = tmp_path_factory.mktemp("native_vehicle") / "QuarterVehicle-native.fmu"
    proc = subprocess.run([sys.executable, str(REPO / "build_vehicle_fmu.py"), "--native",
                           "--output", str(out)], capture_output=True, text=True, cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    return out


@pytest.fixture(scope="module")
def native_brake(native_fmu) -> Path:
    """The session's native twin (tests/conftest.py)."""
    return native_fmu


# --------------------------------------------------------------------------- the interface

def _variables(path):
    with zipfile.ZipFile(path) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    out = []
    for sv in root.find("ModelVariables").findall("ScalarVariable"):
        kind = next(iter(sv))
        out.append((dict(sv.attrib), kind.tag, dict(kind.attrib)))
    return root, out


def test_variables_are_the_pythonfmu_vehicles(native_vehicle_fmu, vehicle_fmu):
    native_root, native = _variables(native_vehicle_fmu)
    ref_root, ref = _variables(vehicle_fmu)
    assert native == ref  # names, vrs, causalities, variabilities, units, starts, bounds, ...
    assert [v[0]["name"] for v in native] == (list(_qv().INPUTS) + list(_qv().OUTPUTS)
                                              + list(_qv().INTEGER_OUTPUTS) + list(_qv().PARAMETERS))
    assert native_root.get("guid") != ref_root.get("guid")
    assert native_root.get("modelName") == ref_root.get("modelName") == "QuarterVehicle"
    cs = native_root.find("CoSimulation")
    assert cs.get("needsExecutionTool") == "false"
    assert cs.get("modelIdentifier") == "QuarterVehicle"
    assert [f.get("name") for f in cs.find("SourceFiles")] == ["fmi2_cs.c"]
    for tag in ("UnitDefinitions", "ModelStructure", "DefaultExperiment"):
        assert ET.tostring(native_root.find(tag)) == ET.tostring(ref_root.find(tag)), tag
    with zipfile.ZipFile(native_vehicle_fmu) as z:
        names = set(z.namelist())
        header = z.read("sources/qv_interface_gen.h").decode()
    assert names == {"modelDescription.xml", "binaries/linux64/QuarterVehicle.so",
                     "sources/fmi2_cs.c", "sources/qv_instance.c", "sources/nat_fmi2.c",
                     "sources/nat_fmi.h", "sources/qv_interface_gen.h"}
    assert native_root.get("guid") in header
    assert native_vehicle.stale(native_vehicle_fmu) is None


def test_library_needs_only_libc_and_libm(native_vehicle_fmu, tmp_path):
    readelf = shutil.which("readelf")
    if readelf is None:
        pytest.skip("no readelf")
    with zipfile.ZipFile(native_vehicle_fmu) as z:
        z.extract("binaries/linux64/QuarterVehicle.so", tmp_path)
    out = subprocess.run([readelf, "-d", str(tmp_path / "binaries/linux64/QuarterVehicle.so")],
                         capture_output=True, text=True, check=True).stdout
    needed = {line.split("[")[1].split("]")[0] for line in out.splitlines() if "(NEEDED)" in line}
    assert needed <= {"libc.so.6", "libm.so.6"}, needed


def test_fmpy_validates_the_native_vehicle(native_vehicle_fmu):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(native_vehicle_fmu)) == []
    from fmpy import read_model_description

    # the shared FMI 2.0 layer has Model Exchange (the brake twin's); the vehicle claims none
    assert read_model_description(str(native_vehicle_fmu)).modelExchange is None


# --------------------------------------------------------------------------- C vs Python

def _torque(t):
    """A varying brake torque [N m]: a ramp, a ripple and a release (0 from 0.9 to 1.0 s)."""
    if 0.9 <= t < 1.0:
        return 0.0
    return min(t / 0.05, 1.0) * 60.0 + 15.0 * math.sin(2.0 * math.pi * 7.0 * t)


def _demand(t):
    """A driver pressure demand [Pa] with steps (the hydraulic lag follows them) and a
    negative value (clipped at 0 by the model)."""
    return 2.0e6 if t < 0.5 else (1.0e6 if t < 0.9 else (-1.0e5 if t < 1.0 else 3.0e6))


def _python_run(parameters, steps, h):
    """QuarterVehicleModel and QuarterVehicle.py's output mapping, in Python."""
    qv = _qv()
    m = qv.QuarterVehicleModel(**parameters)
    m.reset(_demand(0.0))
    rows = []

    def record(d):
        rows.append([m.omega, m.line_pressure(d), m.omega * m.rolling_radius, m.distance,
                     m.deceleration, m.tyre_force, m.adhesion_utilization(), float(m.stopped)])
    record(_demand(0.0))
    for k in range(steps):
        t = k * h
        m.step(h, _torque(t), _demand(t))
        record(_demand(t))  # the input held over the step (set before it, see _fmu_run)
    return np.array(rows)


def _fmu_run(path, parameters, steps, h):
    inst = instance(path)
    f, vr = inst.fmu, inst.vr
    f.setupExperiment(startTime=0.0)
    f.setReal([vr[n] for n in parameters], list(parameters.values()))
    f.setReal([vr["driver_pressure"]], [_demand(0.0)])
    f.enterInitializationMode()
    f.exitInitializationMode()
    outs = [vr[n] for n in REAL_OUTPUTS]
    rows = []

    def record():
        rows.append(list(f.getReal(outs)) + [float(f.getInteger([vr["stopped"]])[0])])
    record()
    for k in range(steps):
        t = k * h
        f.setReal([vr["brake_torque"], vr["driver_pressure"]], [_torque(t), _demand(t)])
        f.doStep(t, h)
        record()
    inst.close()
    return np.array(rows)


CASES = {  # parameters, steps, h: the default stop (pressure lag, the stop at rest) and others
    "default": ({}, 4000, 1e-3),
    "no lag, heavier": ({"tau_hydraulic": 0.0, "mass": 45.0, "p_start": 5e5}, 5000, 1e-3),
    "slow lag, fine step": ({"tau_hydraulic": 0.05, "p_start": 1e6, "v0": 5.0,
                             "rolling_resistance": 0.02, "mu_road": 0.0}, 8000, 2.5e-4),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_c_equations_agree_with_quarter_vehicle_py(case, native_vehicle_fmu, vehicle_fmu):
    """The hand-written C step against QuarterVehicleModel and against the pythonfmu FMU:
    every output to 1e-12 of its column's scale over a run that goes through the lag and
    stops (then stays at rest)."""
    parameters, steps, h = CASES[case]
    py = _python_run(parameters, steps, h)
    c = _fmu_run(native_vehicle_fmu, parameters, steps, h)
    ref = _fmu_run(vehicle_fmu, parameters, steps, h)
    assert py[-1, REAL_OUTPUTS.index("disc_speed")] == 0.0 and py[-1, -1] == 1.0  # stopped
    assert py[0, -1] == 0.0
    lag = py[:, 1]
    assert len(np.unique(lag)) > 100 or parameters.get("tau_hydraulic") == 0.0  # the lag runs
    for other, name in ((py, "quarter_vehicle.py"), (ref, "pythonfmu FMU")):
        for j, col in enumerate(REAL_OUTPUTS + ("stopped",)):
            if col == "adhesion_utilization" and parameters.get("mu_road") == 0.0:
                assert np.array_equal(np.isinf(c[:, j]), np.isinf(other[:, j])), col
                finite = np.isfinite(other[:, j])
                a, b = c[finite, j], other[finite, j]
            else:
                a, b = c[:, j], other[:, j]
            scale = max(float(np.max(np.abs(b))), 1e-300) if len(b) else 1.0
            gap = float(np.max(np.abs(a - b))) / scale if len(b) else 0.0
            assert gap <= 1e-12, (case, name, col, gap)


def test_outputs_read_after_an_input_change_are_the_pythonfmu_vehicles(native_vehicle_fmu, vehicle_fmu):
    """Every output read after the inputs changed and before the next step, in both builds: the
    line pressure of a vehicle without hydraulic lag is the driver's at once."""
    def run(path):
        inst = instance(path)
        f, vr = inst.fmu, inst.vr
        f.setupExperiment(startTime=0.0)
        f.setReal([vr["tau_hydraulic"]], [0.0])
        f.enterInitializationMode()
        f.exitInitializationMode()
        rows = []
        for k in range(20):
            f.setReal([vr["brake_torque"], vr["driver_pressure"]], [_torque(k * 1e-3), 1e5 * (k + 1)])
            rows.append(list(f.getReal([vr[n] for n in REAL_OUTPUTS])))
            f.doStep(k * 1e-3, 1e-3)
        inst.close()
        return np.array(rows)
    c, ref = run(native_vehicle_fmu), run(vehicle_fmu)
    assert list(c[:, REAL_OUTPUTS.index("brake_pressure")]) == [1e5 * (k + 1) for k in range(20)]
    assert np.allclose(c, ref, rtol=1e-12, atol=0.0)


# --------------------------------------------------------------------------- FMI 3.0

def _fmu3_run(path, parameters, steps, h):
    """_fmu_run through FMI 3.0 (the same calls, Float64 and Int32), and the time variable."""
    from harness.simulation.fmu import FMUInstance

    inst = FMUInstance(path, "vehicle3")
    vr = {v.name: v.valueReference for v in inst.model_description.modelVariables}
    f = inst.fmu
    f.setFloat64([vr[n] for n in parameters], list(parameters.values()))
    f.setFloat64([vr["driver_pressure"]], [_demand(0.0)])
    f.enterInitializationMode(startTime=0.0)
    f.exitInitializationMode()
    outs = [vr[n] for n in REAL_OUTPUTS]
    rows = []

    def record():
        rows.append(list(f.getFloat64(outs)) + [float(f.getInt32([vr["stopped"]])[0])])
    record()
    for k in range(steps):
        t = k * h
        f.setFloat64([vr["brake_torque"], vr["driver_pressure"]], [_torque(t), _demand(t)])
        f.doStep(t, h)
        record()
    time = f.getFloat64([vr["time"]])[0]
    inst.close()
    return np.array(rows), time


def test_the_fmi3_build_validates_and_runs_the_fmi2_build_bit_for_bit(native_vehicle_fmu, tmp_path):
    """build_vehicle_fmu.py --native --fmi-version 3: FMI 3.0 CS through the shared nat_fmi3.c,
    the FMI 2.0 build's variables (same value references) plus time; fmpy's validate_fmu finds
    nothing, and every output of every case equals the FMI 2.0 build's, bit for bit."""
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    out = tmp_path / "QuarterVehicle-fmi3.fmu"
    proc = subprocess.run([sys.executable, str(REPO / "build_vehicle_fmu.py"), "--native", "--fmi-version", "3",
                           "--output", str(out)], capture_output=True, text=True, cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    assert validate_fmu(str(out)) == []
    m3, m2 = read_model_description(str(out)), read_model_description(str(native_vehicle_fmu))
    assert m3.fmiVersion == "3.0" and m3.coSimulation.modelIdentifier == "QuarterVehicle"
    v3 = {v.name: (v.valueReference, v.causality) for v in m3.modelVariables}
    assert v3.pop("time")[1] == "independent"
    assert v3 == {v.name: (v.valueReference, v.causality) for v in m2.modelVariables}
    with zipfile.ZipFile(out) as z:
        names = set(z.namelist())
        layer = z.read("sources/nat_fmi3.c")
    assert {"binaries/x86_64-linux/QuarterVehicle.so", "sources/fmi3_cs.c", "sources/qv_instance.c",
            "sources/nat_fmi3.c", "sources/buildDescription.xml"} <= names
    assert layer == (FMU_SRC / "native" / "nat_fmi3.c").read_bytes()  # the brake twin's FMI 3.0 layer
    for case, (parameters, steps, h) in sorted(CASES.items()):
        rows3, time = _fmu3_run(out, parameters, steps, h)
        rows2 = _fmu_run(native_vehicle_fmu, parameters, steps, h)
        assert np.array_equal(rows3, rows2), case
        assert time == pytest.approx(steps * h, rel=1e-12)


# --------------------------------------------------------------------------- refusals, state

BAD_SETS = [("brake_torque", math.nan, "input brake_torque must be finite, got nan"),
            ("driver_pressure", math.inf, "input driver_pressure must be finite, got inf"),
            ("mass", math.nan, "parameter mass must be finite, got nan"),
            ("v0", -math.inf, "parameter v0 must be finite, got -inf")]
BAD_PARAMETERS = [("mass", -1.0, "invalid parameter: parameter mass must be >= 0, got -1.0"),
                  ("tau_hydraulic", -0.5,
                   "invalid parameter: parameter tau_hydraulic must be >= 0, got -0.5"),
                  ("rolling_radius", 0.0,
                   "invalid parameter: parameter rolling_radius must be > 0, got 0.0")]
BAD_STEPS = [0.0, -1e-4, math.inf, math.nan]


@pytest.mark.parametrize("build", ["native", "pythonfmu"])
def test_bad_input_is_refused_as_the_pythonfmu_vehicle_refuses_it(build, native_vehicle_fmu,
                                                                   vehicle_fmu):
    path = native_vehicle_fmu if build == "native" else vehicle_fmu
    check_refusals(path, BAD_SETS, BAD_PARAMETERS, BAD_STEPS)


def test_a_refused_input_changes_nothing_and_state_rollback_repeats(native_vehicle_fmu):
    inst = instance(native_vehicle_fmu)
    f, vr = inst.fmu, inst.vr
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    f.exitInitializationMode()
    outs = [vr[n] for n in REAL_OUTPUTS]
    for k in range(100):
        f.setReal([vr["brake_torque"]], [_torque(k * 1e-3)])
        f.doStep(k * 1e-3, 1e-3)
    state = f.getFMUState()
    blob = f.serializeFMUState(state)
    first = []
    for k in range(100, 400):
        f.setReal([vr["brake_torque"]], [_torque(k * 1e-3)])
        if k % 50 == 0:
            _refused(inst, f.setReal, [vr["brake_torque"]], [math.nan])
        f.doStep(k * 1e-3, 1e-3)
        first.append(f.getReal(outs))
    for restore in (lambda: f.setFMUState(state),
                    lambda: f.setFMUState(f.deserializeFMUState(blob))):
        restore()
        again = []
        for k in range(100, 400):
            f.setReal([vr["brake_torque"]], [_torque(k * 1e-3)])
            f.doStep(k * 1e-3, 1e-3)
            again.append(f.getReal(outs))
        assert again == first
    f.freeFMUState(state)
    inst.close()


def test_forty_refuse_reset_cycles_are_clean_under_valgrind(native_vehicle_fmu, tmp_path):
    """The vehicle's C code under valgrind memcheck in a bare environment, as the brake twin's
    (test_native.py): refused sets and a refused initialization, then stopping runs to the
    end, each followed by fmi2Reset, 40 times on one instance; no error, no leak."""
    from memcheck import memcheck

    from harness.simulation import importers

    host = importers.compile_c_host(tmp_path / "host")
    # a NaN input refused at fmi2SetReal and a negative mass at fmi2ExitInitializationMode (2
    # per cycle, no run); an infinite torque refused at fmi2SetReal, then 0.5 s of braking on
    # the default torque; a clean 0.5 s braking run with a torque
    for k, (start, refusals) in enumerate((
            ({"driver_pressure": math.nan, "mass": -1.0}, 80),
            ({"driver_pressure": 2.0e6, "brake_torque": math.inf}, 40),
            ({"brake_torque": 40.0}, 0))):
        args = importers.c_host_command(native_vehicle_fmu, start, 0.5, 1e-3,
                                        outputs=list(REAL_OUTPUTS), host=host,
                                        workdir=tmp_path / str(k), options=["--cycles", "40"])
        assert memcheck(args).stdout.split() == ["cycles", "40", "refused", str(refusals)]


# --------------------------------------------------------------------------- the closed loop

def test_closed_loop_with_both_native_fmus_equals_the_pythonfmu_vehicles(native_brake,
                                                                          native_vehicle_fmu,
                                                                          vehicle_fmu):
    """The harness master with the native vehicle reproduces it with the pythonfmu vehicle
    (same brake twin), in both exchange orders, to 1e-12 of each column's scale."""
    from harness.simulation import cosim

    for exchange in cosim.EXCHANGES:
        a = cosim.run_closed_loop(native_brake, native_vehicle_fmu, stop_time=0.3, step=1e-4,
                                  exchange=exchange)
        b = cosim.run_closed_loop(native_brake, vehicle_fmu, stop_time=0.3, step=1e-4,
                                  exchange=exchange)
        for col in a.dtype.names:
            scale = max(float(np.max(np.abs(b[col]))), 1e-300)
            assert float(np.max(np.abs(a[col] - b[col]))) <= 1e-12 * scale, (exchange, col)


def test_cli_vehicle_native_builds_the_default_vehicle_and_the_runs_agree(tmp_path):
    """discbrake vehicle --brake native --vehicle native: both default native builds made
    once (no pythonfmu FMU built), master/container/SSP agree (exit 0), and the printed
    OMSimulator line needs no host-env."""
    env = dict(os.environ, DISCBRAKE_ARTIFACTS=str(tmp_path / "artifacts"))
    cmd = [sys.executable, "-m", "harness", "vehicle", "--brake", "native", "--vehicle", "native",
           "--stop-time", "0.3", "--no-progress", "--output-dir", str(tmp_path)]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, env=env)
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-3000:]
    built = tmp_path / "artifacts" / "QuarterVehicle-native.fmu"
    assert f"vehicle: the native C build {built}" in proc.stdout
    assert "container vs master" in proc.stdout and "ssp vs master" in proc.stdout
    assert "runs under env -i" in proc.stdout and "host-env" not in proc.stdout
    assert not (tmp_path / "artifacts" / "QuarterVehicle.fmu").exists()
    assert not (tmp_path / "artifacts" / "DiscBrake7DOF.fmu").exists()
    assert native_vehicle.stale(built) is None
    from harness.simulation import ssp

    with zipfile.ZipFile(tmp_path / f"{ssp.SYSTEM_NAME}.ssp") as z:
        inner = [n for n in z.namelist() if n.endswith(".fmu")]
        assert len(inner) == 2
        for name in inner:
            with zipfile.ZipFile(z.open(name)) as fmu:
                md = fmu.read("modelDescription.xml").decode()
                assert 'needsExecutionTool="false"' in md, name
                assert not any(n.endswith(".py") for n in fmu.namelist()), name
    mtime = built.stat().st_mtime_ns
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, env=env)
    assert proc.returncode == 0 and "rebuilding" not in proc.stderr
    assert built.stat().st_mtime_ns == mtime  # up to date: used as it is
    bad = cmd[:4] + ["--vehicle", "native", "--vehicle-fmu", str(built)]
    proc = subprocess.run(bad, capture_output=True, text=True, cwd=tmp_path, env=env)
    assert proc.returncode == 2 and "--vehicle native with --vehicle-fmu" in proc.stderr


def test_a_stale_native_vehicle_is_named(native_vehicle_fmu, tmp_path):
    old = tmp_path / "QuarterVehicle-native.fmu"
    with zipfile.ZipFile(native_vehicle_fmu) as zin, zipfile.ZipFile(old, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "sources/fmi2_cs.c":
                data += b"\n/* older */\n"
            zout.writestr(item, data)
    assert native_vehicle.stale(old) == "fmi2_cs.c changed since it was built"


# --------------------------------------------------------------------------- OMSimulator

def test_omsimulator_runs_the_all_native_ssp_under_a_bare_env_i(native_brake, native_vehicle_fmu,
                                                                 tmp_path):
    """env -i OMSimulator --stopTime=1 on the SSP whose two FMUs are native: exit 0, no
    warning, and the result matches the harness master's Gauss-Seidel run (skipped without
    OMSimulator on PATH or $OMSIMULATOR)."""
    from harness.simulation import ssp
    from test_system_tools import _oms_matches_gauss_seidel, _omsimulator

    exe = _omsimulator()
    if exe is None:
        pytest.skip("no OMSimulator on PATH and no $OMSIMULATOR")
    stop, h = 1.0, 1e-4
    path = ssp.write_ssp(native_brake, native_vehicle_fmu, tmp_path / f"{ssp.SYSTEM_NAME}.ssp",
                         stop_time=stop, step=h)
    cmd = ["env", "-i", exe, f"--stopTime={stop:g}", "--tempDir=./oms-temp", str(path)]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, timeout=900)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out
    assert "warning" not in out.lower() and "error" not in out.lower(), out
    _oms_matches_gauss_seidel(tmp_path, native_brake, native_vehicle_fmu, stop, h)
