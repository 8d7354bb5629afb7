"""The FMU and the closed-loop SSP in system tools no one on this project wrote (issue 11).

* the SSP carries OMSimulator's vendor annotations under the literal element names
  OMSimulator's pugixml code looks up (it matches prefixed names, not namespaces);
* the master loop's two exchange orders (Jacobi, Gauss-Seidel = OMSimulator's) differ
  by O(h), and each records the values it passes on (angular momentum balance);
* ``discbrake host-env`` prints export lines after which a plain C host runs the FMU;
* with an OMSimulator on PATH (or $OMSIMULATOR), the SSP runs in it unmodified, with
  no warning, and matches the Gauss-Seidel master (skipped otherwise; CI has none); it runs
  the native twin alone in an empty environment (env -i) matching fmpy, and the twin's
  closed-loop SSP with only the two host-env variables (the quarter vehicle's) matching the
  Gauss-Seidel master;
* with an fmuCheck (FMU Compliance Checker) on PATH or in $FMUCHECK, it passes the FMU after
  host-env, and runs the native C twin in an empty environment (env -i) matching fmpy.
"""
from __future__ import annotations

import csv
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path
from xml.dom import minidom

import numpy as np
import pytest

from discbrake7dof.physics import RPM

REPO = Path(__file__).resolve().parents[1]
J_EQ = 1.0 + 30.0 * 0.318 ** 2          # vehicle defaults, as in test_system.py
T_RR = 0.01 * 30.0 * 9.80665 * 0.318


def _children(node, name):
    return [c for c in node.childNodes if c.nodeType == c.ELEMENT_NODE and c.tagName == name]


def _oms_info(parent):
    """oms:SimulationInformation under parent's OMSimulator annotation, by literal names."""
    (anns,) = _children(parent, "ssd:Annotations")
    (ann,) = [a for a in _children(anns, "ssc:Annotation")
              if a.getAttribute("type") == "org.openmodelica"]
    (oms,) = _children(ann, "oms:Annotations")
    (info,) = _children(oms, "oms:SimulationInformation")
    return info


@pytest.mark.parametrize("boundary", [True, False])
def test_ssd_has_omsimulator_annotations_and_stays_valid(fmu_path, vehicle_fmu, tmp_path, boundary):
    from harness.simulation import ssp

    path = ssp.write_ssp(fmu_path, vehicle_fmu, tmp_path / "x.ssp", stop_time=2.5, step=2e-4,
                         boundary=boundary)
    assert ssp.validate_ssp(path) == []  # both SSP 1.0 schemas still accept it
    with zipfile.ZipFile(path) as z:
        doc = minidom.parseString(z.read("SystemStructure.ssd"))
    root = doc.documentElement
    assert root.tagName == "ssd:SystemStructureDescription" and root.getAttribute("version") == "1.0"
    (system,) = _children(root, "ssd:System")
    # OMSimulator's Model::getSystemTypeHelper: a weakly coupled system needs a description
    (master,) = _children(_oms_info(system), "oms:FixedStepMaster")
    assert master.getAttribute("description") == "oms-ma"
    assert float(master.getAttribute("stepSize")) == 2e-4
    # Annotations is the last child of ssd:System in the SSP 1.0 schema
    elements = [c.tagName for c in system.childNodes if c.nodeType == c.ELEMENT_NODE]
    assert elements[-1] == "ssd:Annotations"
    (experiment,) = _children(root, "ssd:DefaultExperiment")
    assert float(experiment.getAttribute("stopTime")) == 2.5
    info = _oms_info(experiment)  # without it OMSimulator warns "Wrong/deprecated content"
    assert info.getAttribute("resultFile").endswith(".csv")
    assert info.getAttribute("signalFilter") == ".*"


def test_ssd_validation_catches_a_misplaced_annotation(fmu_path, vehicle_fmu, tmp_path):
    """The schema check sees the annotation's place: ssd:Annotations before ssd:Elements fails."""
    from harness.simulation import ssp

    path = ssp.write_ssp(fmu_path, vehicle_fmu, tmp_path / "x.ssp")
    with zipfile.ZipFile(path) as z:
        doc = minidom.parseString(z.read("SystemStructure.ssd"))
    (system,) = _children(doc.documentElement, "ssd:System")
    (anns,) = _children(system, "ssd:Annotations")
    system.insertBefore(system.removeChild(anns), _children(system, "ssd:Elements")[0])
    bad = tmp_path / "bad.ssp"
    with zipfile.ZipFile(path) as zin, zipfile.ZipFile(bad, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            zout.writestr(item, doc.toxml(encoding="UTF-8") if item.filename.endswith(".ssd") else data)
    assert any("schema" in p for p in ssp.validate_ssp(bad))


# --------------------------------------------------------------------------- exchange orders

@pytest.fixture(scope="module")
def orders(fmu_path, vehicle_fmu):
    """0.5 s of the stop (still rolling) in both orders at h = 2e-4 and 1e-4 s."""
    from harness.simulation import cosim

    rec = (("vehicle", "disc_speed"), ("vehicle", "vehicle_speed"), ("brake", "brake_torque"),
           ("brake", "a_y1"))
    return {(h, ex): cosim.run_closed_loop(fmu_path, vehicle_fmu, stop_time=0.5, step=h,
                                           exchange=ex, record=rec)
            for h in (2e-4, 1e-4) for ex in cosim.EXCHANGES}


@pytest.mark.parametrize("exchange", ["jacobi", "gauss-seidel"])
def test_each_order_records_the_torque_it_passes_on(orders, exchange):
    """The vehicle integrates the torque it is given at each communication point; each
    order records that value (Jacobi: before the exchange, Gauss-Seidel: after), so the
    disc's loss of angular momentum is the sum of the recorded torques times h."""
    h = 1e-4
    res = orders[(h, exchange)]
    w, T = res["vehicle.disc_speed"], res["brake.brake_torque"]
    assert np.all(w > 0) and T.max() > 30
    impulse = np.sum(T[:-1] + T_RR) * h
    assert J_EQ * (w[0] - w[-1]) == pytest.approx(impulse, rel=1e-9)


def test_gauss_seidel_differs_from_jacobi_by_order_h(orders):
    gaps = {}
    for h in (2e-4, 1e-4):
        j, g = orders[(h, "jacobi")], orders[(h, "gauss-seidel")]
        assert np.array_equal(j["time"], g["time"])
        # the first sample (after the same initial exchange) is the same
        assert j[0].tolist() == g[0].tolist()
        v = j["vehicle.vehicle_speed"]
        gaps[h] = float(np.max(np.abs(g["vehicle.vehicle_speed"] - v)) / np.max(np.abs(v)))
    assert gaps[1e-4] > 1e-7, "the two orders gave the same result: no Gauss-Seidel exchange"
    assert 1.7 < gaps[2e-4] / gaps[1e-4] < 2.3, gaps  # first order in h


def test_unknown_exchange_is_a_usage_error(fmu_path, vehicle_fmu):
    from harness.errors import UsageError
    from harness.simulation import cosim

    with pytest.raises(UsageError, match="exchange"):
        cosim.run_closed_loop(fmu_path, vehicle_fmu, stop_time=0.01, step=1e-3, exchange="seidel")


def test_a_long_closed_loop_shows_progress(fmu_path, vehicle_fmu, monkeypatch, capsys):
    """The master loop shows a bar over simulated time on long runs, none when told not to."""
    from harness.simulation import cosim, fmu

    monkeypatch.setattr(fmu, "PROGRESS_STEPS", 20)
    cosim.run_closed_loop(fmu_path, vehicle_fmu, stop_time=0.05, step=1e-3, progress=True)
    assert "closed loop" in capsys.readouterr().err
    cosim.run_closed_loop(fmu_path, vehicle_fmu, stop_time=0.05, step=1e-3, progress=False)
    assert "closed loop" not in capsys.readouterr().err


def test_cli_vehicle_gauss_seidel_prints_the_gap(fmu_path, vehicle_fmu, tmp_path):
    proc = subprocess.run([sys.executable, "-m", "harness", "vehicle", "--fmu", str(fmu_path),
                           "--vehicle-fmu", str(vehicle_fmu), "--stop-time", "0.1",
                           "--exchange", "gauss-seidel", "--output-dir", str(tmp_path)],
                          capture_output=True, text=True, cwd=REPO)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    line = next(x for x in proc.stdout.splitlines() if "master gauss-seidel vs master jacobi" in x)
    gap = float(line.split("worst relative difference ")[1].split()[0])
    assert 0 < gap < 0.5, line
    assert (tmp_path / "closed_loop_master_gauss_seidel.csv").is_file()


# --------------------------------------------------------------------------- host-env

def _shell_env(python_cmd: str) -> dict:
    """The environment a shell has after eval "$(discbrake host-env)", from a clean one."""
    base = {k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "PYTHONHOME", "PYTHONPATH")}
    script = f'eval "$({python_cmd} -m harness host-env)" && env -0'
    proc = subprocess.run(["bash", "-c", script], capture_output=True, env=base, cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    env = dict(x.split("=", 1) for x in proc.stdout.decode().split("\0") if "=" in x)
    return env


@pytest.mark.parametrize("python, said", [
    ("/bin/true", "--python /bin/true: not a Python interpreter"),
    ("/bin/echo", "--python /bin/echo: not a Python interpreter"),
    ("", "--python needs a path, got an empty one")])
def test_host_env_refuses_a_python_that_is_none(python, said, capsys):
    """A program that runs but is no Python (or no path at all) is the user's input: exit 2
    naming --python, not an internal error or a permission error on ''."""
    from harness.cli import main

    if python and not Path(python).is_file():
        pytest.skip(f"no {python} here")
    assert main(["host-env", "--python", python]) == 2
    err = capsys.readouterr().err
    assert said in err and "internal error" not in err


def test_host_env_lets_a_plain_c_host_run_the_fmu(fmu_path, tmp_path):
    from harness.simulation import importers

    try:
        host = importers.compile_c_host(tmp_path / "host")
        importers.libpython()
    except FileNotFoundError as exc:
        pytest.skip(str(exc))
    env = _shell_env(sys.executable)
    assert env["LD_PRELOAD"] == str(importers.libpython())
    assert env["PYTHONHOME"] == sys.base_prefix
    env.pop("PYTHONPATH", None)
    start = {"brake_pressure": 1000.0 / 3.6e-4, "disc_speed": 150.0 * RPM}
    res = importers.run_c_host(fmu_path, start, 0.05, 1e-4, host=host, workdir=tmp_path / "a", env=env)
    ref = importers.run_fmpy(fmu_path, start, 0.05, 1e-4)
    worst = importers.compare(res, ref)
    assert max(worst.values()) <= 1e-9, worst
    # and the host needs them: without the preload it cannot load the FMU
    bare = {k: v for k, v in env.items() if k not in ("LD_PRELOAD", "PYTHONHOME")}
    with pytest.raises(RuntimeError, match="C host failed"):
        importers.run_c_host(fmu_path, start, 0.05, 1e-4, host=host, workdir=tmp_path / "b", env=bare)


def test_host_env_refuses_a_python_that_is_not_there():
    proc = subprocess.run([sys.executable, "-m", "harness", "host-env", "--python", "/no/such/python"],
                          capture_output=True, text=True, cwd=REPO)
    assert proc.returncode == 2 and "cannot run it" in proc.stderr


# --------------------------------------------------------------------------- OMSimulator

def _omsimulator():
    exe = os.environ.get("OMSIMULATOR") or shutil.which("OMSimulator")
    return exe if exe and Path(exe).is_file() else None


def _oms_last_rows(csv_path, h):
    """OMSimulator's result CSV as (header, data, rows of each time point's last record, step
    indices); it emits each time point twice (after the step, after the exchange): the last
    is the exchanged state."""
    with open(csv_path) as f:
        rows = list(csv.reader(f))
    head, data = [x.strip() for x in rows[0]], np.array(rows[1:], dtype=float)
    t = data[:, head.index("time")]
    _, first_of_reversed = np.unique(t[::-1], return_index=True)
    last = len(t) - 1 - first_of_reversed
    k = np.rint(t[last] / h).astype(int)
    assert np.array_equal(k, np.arange(len(k)))
    return head, data, last, k


def _oms_matches_gauss_seidel(tmp_path, brake_fmu, vehicle_fmu, stop, h):
    """OMSimulator's result reproduces the harness's Gauss-Seidel master on its time points."""
    from harness.simulation import cosim, ssp

    head, data, last, k = _oms_last_rows(tmp_path / f"{ssp.SYSTEM_NAME}_res.csv", h)
    assert data[-1, head.index("time")] == pytest.approx(stop)
    runs = {ex: cosim.run_closed_loop(brake_fmu, vehicle_fmu, stop_time=stop, step=h, exchange=ex)
            for ex in cosim.EXCHANGES}
    for col in ("brake.a_y1", "brake.brake_torque", "vehicle.vehicle_speed"):
        name = next(c for c in head if c.endswith("." + col))
        a = data[last, head.index(name)]
        gap = {ex: float(np.max(np.abs(a - r[col][k])) / np.max(np.abs(r[col]))) for ex, r in runs.items()}
        # the CSV holds 12 significant digits; the Jacobi order is far off
        assert gap["gauss-seidel"] <= 1e-10 and gap["jacobi"] > 1e-6, (col, gap)


def _host_env_only() -> dict:
    """The two variables of discbrake host-env and nothing else (env -i plus those two)."""
    from harness.commands.host_env import lines

    return dict(line.removeprefix("export ").split("=", 1) for line in lines())


def _native_twin(tmp_path) -> Path:
    from harness.building import native_build

    reason = native_build.unavailable_reason()
    if reason is not None:
        pytest.skip(f"native twin not buildable: {reason}")
    return native_build.build_native(tmp_path / "DiscBrake7DOF-native.fmu", windows=False)


def test_omsimulator_runs_the_ssp_unmodified(fmu_path, vehicle_fmu, tmp_path):
    """OMSimulator (built locally; not in CI) runs the SSP as written, with no warning,
    to the stop time, and reproduces the Gauss-Seidel master on its time points."""
    from harness.commands.host_env import lines
    from harness.simulation import ssp

    exe = _omsimulator()
    if exe is None:
        pytest.skip("no OMSimulator on PATH and no $OMSIMULATOR")
    stop, h = 0.2, 1e-4
    path = ssp.write_ssp(fmu_path, vehicle_fmu, tmp_path / f"{ssp.SYSTEM_NAME}.ssp",
                         stop_time=stop, step=h)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    for line in lines():
        k, v = line.removeprefix("export ").split("=", 1)
        env[k] = v
    # OMSimulator's command line sets the stop time from --stopTime (default 1 s) for SSPs
    proc = subprocess.run([exe, f"--stopTime={stop}", str(path)], capture_output=True, text=True,
                          env=env, cwd=tmp_path, timeout=600)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out
    assert "warning" not in out.lower() and "error" not in out.lower(), out
    _oms_matches_gauss_seidel(tmp_path, fmu_path, vehicle_fmu, stop, h)


@pytest.mark.fmu  # builds its own twin (no fmu fixture for conftest to see)
def test_omsimulator_runs_the_native_twin_in_a_clean_environment(tmp_path):
    """OMSimulator in an empty environment (env -i: no LD_PRELOAD, no PYTHONHOME, no PATH)
    runs the native C twin alone from a Lua script, at a squealing operating point with a
    1e-4 s step, with exit 0 and no warning, and its a_y1 matches the twin through fmpy to
    1e-10 of max|a_y1| (the CSV's 12 digits; skipped without OMSimulator or a C compiler)."""
    from harness.simulation.fmu import FMURunner

    exe = _omsimulator()
    if exe is None:
        pytest.skip("no OMSimulator on PATH and no $OMSIMULATOR")
    twin = _native_twin(tmp_path)
    stop, h = 0.05, 1e-4
    start = {"brake_pressure": 1000.0 / 3.6e-4, "disc_speed": 150.0 * RPM}
    script = tmp_path / "twin_alone.lua"
    script.write_text(
        'oms_setTempDirectory("./oms-temp")\n'
        'oms_newModel("m")\n'
        'oms_addSystem("m.root", oms_system_wc)\n'
        f'oms_addSubModel("m.root.brake", "{twin.name}")\n'
        f'oms_setReal("m.root.brake.brake_pressure", {start["brake_pressure"]!r})\n'
        f'oms_setReal("m.root.brake.disc_speed", {start["disc_speed"]!r})\n'
        f'oms_setFixedStepSize("m.root", {h!r})\n'
        f'oms_setStopTime("m", {stop!r})\n'
        'oms_setResultFile("m", "twin_alone_res.csv")\n'
        'oms_instantiate("m"); oms_initialize("m"); oms_simulate("m")\n'
        'oms_terminate("m"); oms_delete("m")\n')
    proc = subprocess.run([exe, script.name], capture_output=True, text=True, env={},
                          cwd=tmp_path, timeout=600)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out
    assert "warning" not in out.lower() and "error" not in out.lower(), out
    head, data, last, k = _oms_last_rows(tmp_path / "twin_alone_res.csv", h)
    assert len(k) == 501
    a_oms = data[last, head.index("m.root.brake.a_y1")]
    with FMURunner(twin) as runner:
        ref = runner.run(start, stop_time=stop, output_interval=h, outputs=["a_y1"])
    assert len(ref) == len(k)
    scale = float(np.max(np.abs(ref["a_y1"])))
    assert scale > 1.0  # the operating point squeals: a real signal, not zeros
    assert float(np.max(np.abs(a_oms - ref["a_y1"]))) <= 1e-10 * scale


def test_omsimulator_runs_the_twins_ssp_with_only_the_vehicles_host_env(vehicle_fmu, tmp_path):
    """The closed-loop SSP with the native twin as the brake (as discbrake vehicle --brake
    native writes it): in an empty environment OMSimulator stops at the quarter vehicle, a
    pythonfmu FMU (undefined _Py_NoneStruct), not at the twin; with the two host-env variables
    and nothing else it runs to the stop time with no warning and reproduces the Gauss-Seidel
    master (skipped without OMSimulator or a C compiler)."""
    from harness.simulation import ssp

    exe = _omsimulator()
    if exe is None:
        pytest.skip("no OMSimulator on PATH and no $OMSIMULATOR")
    twin = _native_twin(tmp_path)
    stop, h = 0.2, 1e-4
    path = ssp.write_ssp(twin, vehicle_fmu, tmp_path / f"{ssp.SYSTEM_NAME}.ssp",
                         stop_time=stop, step=h)
    cmd = [exe, f"--stopTime={stop}", "--tempDir=./oms-temp", str(path)]
    clean = subprocess.run(cmd, capture_output=True, text=True, env={}, cwd=tmp_path, timeout=600)
    out = clean.stdout + clean.stderr
    assert clean.returncode != 0, out
    assert "QuarterVehicle.so" in out and "_Py_NoneStruct" in out, out
    assert "DiscBrake7DOF" not in out, out
    proc = subprocess.run(cmd, capture_output=True, text=True, env=_host_env_only(), cwd=tmp_path,
                          timeout=600)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out
    assert "warning" not in out.lower() and "error" not in out.lower(), out
    _oms_matches_gauss_seidel(tmp_path, twin, vehicle_fmu, stop, h)


# --------------------------------------------------------------------------- held inputs

def test_pythonfmu_cannot_take_input_derivatives(fmu_path, tmp_path):
    """pythonfmu 0.7.0's fmi2.cpp answers fmi2SetRealInputDerivatives with fmi2Error
    ("FMI function not supported"), so the FMU declares canInterpolateInputs="false" and
    a host can only hold the inputs over a step."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave, fmi2Error
    from fmpy.fmi1 import FMICallException

    md = read_model_description(str(fmu_path))
    assert md.coSimulation.canInterpolateInputs is False
    unzip = extract(str(fmu_path), unzipdir=str(tmp_path / "u"))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="derivatives")
    fmu.instantiate()
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        vr = next(v.valueReference for v in md.modelVariables if v.name == "brake_pressure")
        with pytest.raises(FMICallException) as info:
            fmu.setRealInputDerivatives([vr], [1], [4e6])
        assert info.value.status == fmi2Error
    finally:
        fmu.freeInstance()


def _ramp(p_end: float, t_end: float, rpm: float = 100.0):
    from harness.analysis.braking import SIGNAL_DTYPE

    return np.array([(0.0, 0.0, rpm * RPM), (t_end, p_end, rpm * RPM)], dtype=SIGNAL_DTYPE)


def test_steps_per_output_keeps_every_jump_within_its_limit():
    from harness.analysis import braking
    from harness.simulation.held_inputs import JUMP_LIMIT, MAX_STEPS_PER_OUTPUT, steps_per_output

    for sig, dt in ((_ramp(2e6, 0.5), 1e-4), (_ramp(2e6, 0.5), 1e-3), (braking.stop_signals(), 1e-4),
                    (braking.stop_signals(), 1e-3), (_ramp(1e5, 3.0), 1e-4)):
        held = steps_per_output(sig, dt)
        assert held.converged() and held.step * held.steps == pytest.approx(dt)
        jumps = held.jumps()
        assert all(jumps[k] <= JUMP_LIMIT[k] * (1 + 1e-9) for k in jumps)
        if held.steps > 1:  # and no fewer steps would do
            assert any(r * dt / (held.steps - 1) > JUMP_LIMIT[k] for k, r in held.rates.items())
    # a jump in the table (two rows at one time) cannot be resolved by any step
    step = np.array([(0.0, 0.0, 10.0), (0.1, 0.0, 10.0), (0.1, 1e6, 10.0), (0.2, 1e6, 10.0)],
                    dtype=braking.SIGNAL_DTYPE)
    held = steps_per_output(step, 1e-4)
    assert held.steps == MAX_STEPS_PER_OUTPUT and not held.converged()
    assert "NOT converged" in held.summary()


def test_held_ramp_converges_at_the_chosen_step(fmu_path):
    """A 4 MPa/s pressure ramp at 100 rpm: held over the output interval (1e-4 s) the
    staircase excites the brake (RMS a_y1 off by ~4 %, mean a_x1 ~0.2 m/s2 instead of ~0);
    at the step steps_per_output chooses, halving the step again changes RMS a_y1 by
    < 0.2 % and the mean a_x1 bias (proportional to the step) is 10x smaller."""
    from harness.simulation.fmu import FMURunner
    from harness.simulation.held_inputs import steps_per_output

    sig = _ramp(4e5, 0.1)
    held = steps_per_output(sig, 1e-4)
    assert held.steps > 1
    stats = {}
    with FMURunner(fmu_path) as runner:
        for k in (1, held.steps, 2 * held.steps):
            res = runner.run({"brake_pressure": 0.0, "disc_speed": 100 * RPM}, stop_time=0.1,
                             output_interval=1e-4, input_signals=sig, outputs=["a_y1", "a_x1"],
                             steps_per_output=k)
            assert len(res) == 1001 and res["time"][-1] == pytest.approx(0.1)
            w = res["time"] >= 0.05
            stats[k] = (float(np.sqrt(np.mean(res["a_y1"][w] ** 2))), float(np.mean(res["a_x1"][w])))
    ref = stats[2 * held.steps]
    assert abs(stats[held.steps][0] - ref[0]) <= 2e-3 * ref[0], stats
    assert abs(stats[1][0] - ref[0]) >= 2e-2 * ref[0], stats
    assert abs(stats[held.steps][1]) <= 0.15 * abs(stats[1][1]), stats


def test_cli_history_inputs_says_which_step(fmu_path, tmp_path):
    ramp = tmp_path / "ramp.csv"
    ramp.write_text("time,brake_pressure[MPa],disc_speed[rpm]\n0,0,100\n0.02,0.08,100\n")
    proc = subprocess.run([sys.executable, "-m", "harness", "history", "--fmu", str(fmu_path),
                           "--inputs", str(ramp), "--output-interval", "1e-3", "--no-progress",
                           "--output-dir", str(tmp_path / "out")], capture_output=True, text=True,
                          cwd=REPO)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "inputs held over communication steps of 1e-05 s (100 per output interval 0.001 s)" \
        in proc.stdout, proc.stdout
    with open(tmp_path / "out" / "ramp" / "result.csv") as f:
        assert sum(1 for _ in f) == 1 + 21  # the output interval's rows, not the step's


def test_clamp_force_follows_the_held_pressure_and_the_parameters(fmu_path):
    """The adapter caches the clamp force between steps: it must follow every change of
    the pressure (held over each step) and of A_piston (a new run on the same instance)."""
    from harness.simulation.fmu import FMURunner
    from discbrake7dof.physics import DEFAULT

    sig = _ramp(2e6, 0.01)
    with FMURunner(fmu_path) as runner:
        res = runner.run({"brake_pressure": 0.0, "disc_speed": 100 * RPM}, stop_time=0.01,
                         output_interval=1e-4, input_signals=sig, outputs=["clamp_force"])
        held = np.interp(res["time"][:-1], sig["time"], sig["brake_pressure"])
        assert np.allclose(res["clamp_force"][1:], held * DEFAULT.A_piston, rtol=1e-12, atol=1e-9)
        assert len(np.unique(res["clamp_force"])) > 90
        forces = []
        for area in (DEFAULT.A_piston, 2 * DEFAULT.A_piston):  # same pressure, new parameters
            r = runner.run({"brake_pressure": 1e6, "disc_speed": 100 * RPM, "A_piston": area},
                           stop_time=1e-3, output_interval=1e-4, outputs=["clamp_force"])
            forces.append(float(r["clamp_force"][-1]))
    assert forces == pytest.approx([1e6 * DEFAULT.A_piston, 2e6 * DEFAULT.A_piston], rel=1e-12)


def test_clamp_force_after_restoring_a_state_of_other_parameters(fmu_path, tmp_path):
    """A serialized FMU state carries its parameters: restored into an instance built with
    another A_piston at the same pressure, the clamp force is the state's, not a cached one."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    from discbrake7dof.physics import DEFAULT

    md = read_model_description(str(fmu_path))
    unzip = extract(str(fmu_path), unzipdir=str(tmp_path / "u"))
    vr = {v.name: v.valueReference for v in md.modelVariables}

    def started(area, name):
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip,
                        modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.setReal([vr["A_piston"], vr["brake_pressure"], vr["disc_speed"]], [area, 1e6, 100 * RPM])
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        fmu.doStep(0.0, 1e-4)
        return fmu

    a, b = started(DEFAULT.A_piston, "a"), started(2 * DEFAULT.A_piston, "b")
    try:
        blob = a.serializeFMUstate(a.getFMUstate())
        b.setFMUstate(b.deSerializeFMUstate(blob))
        b.doStep(1e-4, 1e-4)
        assert b.getReal([vr["clamp_force"]])[0] == pytest.approx(1e6 * DEFAULT.A_piston, rel=1e-12)
    finally:
        a.freeInstance()
        b.freeInstance()


def _fmucheck() -> str:
    exe = os.environ.get("FMUCHECK") or shutil.which("fmuCheck.linux64")
    if not exe or not Path(exe).is_file():
        pytest.skip("no fmuCheck.linux64 on PATH and no $FMUCHECK")
    return exe


def test_fmucheck_passes_after_host_env(fmu_path, tmp_path):
    """The FMU Compliance Checker (built locally; not in CI) in the environment that
    eval "$(discbrake host-env)" leaves: 0 warnings, 0 errors (skipped without one)."""
    exe = _fmucheck()
    env = _shell_env(sys.executable)
    env.pop("PYTHONPATH", None)
    proc = subprocess.run([exe, "-h", "1e-4", "-s", "0.05", "-o", str(tmp_path / "out.csv"),
                           str(fmu_path)], capture_output=True, text=True, env=env, cwd=tmp_path,
                          timeout=600)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out
    assert "0 Warning(s)" in out and "0 Error(s)" in out, out


@pytest.mark.fmu  # builds its own twin (no fmu fixture for conftest to see)
def test_fmucheck_runs_the_native_twin_in_a_clean_environment(tmp_path):
    """The native C twin needs no Python: the FMU Compliance Checker runs it in an empty
    environment (no LD_PRELOAD, no PYTHONHOME, as env -i) with 0 warnings and 0 errors, and
    its a_y1 (a squealing operating point, one output per 1e-4 s step, inputs from a CSV)
    matches the twin run through fmpy at the same step to 1e-9 of max|a_y1| (skipped without
    an fmuCheck or a C compiler)."""
    from harness.building import native_build
    from harness.simulation.fmu import FMURunner

    exe = _fmucheck()
    reason = native_build.unavailable_reason()
    if reason is not None:
        pytest.skip(f"native twin not buildable: {reason}")
    fmu = native_build.build_native(tmp_path / "X-native.fmu", windows=False)
    start = {"brake_pressure": 1000.0 / 3.6e-4, "disc_speed": 150.0 * RPM}
    inputs = tmp_path / "inputs.csv"
    inputs.write_text("time,brake_pressure,disc_speed\n"
                      + "".join(f"{t!r},{start['brake_pressure']!r},{start['disc_speed']!r}\n"
                                for t in (0.0, 1.0)))
    (tmp_path / "unpack").mkdir()
    out_csv = tmp_path / "out.csv"
    env = {}  # env -i: nothing inherited, so no LD_PRELOAD/PYTHONHOME/PATH
    proc = subprocess.run([exe, "-h", "1e-4", "-s", "0.05", "-n", "0", "-i", str(inputs),
                           "-t", str(tmp_path / "unpack"), "-o", str(out_csv), str(fmu)],
                          capture_output=True, text=True, env=env, cwd=tmp_path, timeout=600)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out
    assert "Simulation finished successfully at time 0.05" in out, out
    assert "0 warning(s) and error(s)" in out and "0 Warning(s)" in out and "0 Error(s)" in out, out
    with open(out_csv, newline="") as f:
        rows = list(csv.DictReader(f))
    t_chk = np.array([float(r["time"]) for r in rows])
    a_chk = np.array([float(r["a_y1"]) for r in rows])
    with FMURunner(fmu) as runner:
        ref = runner.run(start, stop_time=0.05, output_interval=1e-4, outputs=["a_y1"])
    assert len(t_chk) == len(ref) == 501
    assert np.allclose(t_chk, ref["time"], rtol=0, atol=1e-12)
    scale = float(np.max(np.abs(ref["a_y1"])))
    assert scale > 1.0  # the operating point squeals: a real signal, not zeros
    assert float(np.max(np.abs(a_chk - ref["a_y1"]))) <= 1e-9 * scale
