"""System-level use of the brake FMU (issue 5): stop and drag manoeuvres, the closed loop
with the QuarterVehicle FMU three ways, the SSP and container checks, and the brake FMU
under independent importers.

Tolerances (measured values in brackets, default parameters):
* onset speed of the 2 MPa stop vs the eigenvalue critical speed: 0.5 % [+0.14 %; an
  envelope shifted by a quarter window, 10 ms of a stop that loses 139 rpm/s, moves it
  by about 1 %];
* onset speed of the drag sweep (100/150 rpm) vs critical speed: 3 % [+1.1 %, the error
  of linear interpolation between two drags]; each drag's envelope growth rate vs the
  largest real eigenvalue part: 0.03 1/s [0.005];
* closed loop, master vs container vs SSP over the first second of the stop: 1e-12
  relative to each column's scale [0, bit for bit: the same Jacobi scheme and step; the
  whole 3.5 s stop agrees bit for bit as well, checked with ``discbrake vehicle``];
* closed loop, libcosim running the SSP vs the master: 1e-9 [8e-14];
* closed-loop stop (master): onset speed vs critical speed 3 % [-0.02 %]; angular
  momentum balance of the wheel 1e-9;
* brake FMU under fmpy / libcosim / container / C host: 1e-9 relative [3e-14].
"""
from __future__ import annotations

import math
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from discbrake7dof.physics import RPM
from discbrake7dof.physics import DEFAULT  # the paper's brake, passed explicitly

REPO = Path(__file__).resolve().parent.parent

ONSET_TOL = 0.03
STOP_ONSET_TOL = 0.005
GROWTH_TOL = 0.03
LOOP_TOL = 1e-12
IMPORTER_TOL = 1e-9


# --------------------------------------------------------------------------- stop and drag

def test_stop_onset_speed_matches_eigenvalue_critical_speed(runner, tmp_path):
    from harness.analysis import braking as system
    from harness.presentation import stop_and_drag

    stop = system.run_stop(runner, p=DEFAULT)  # 2 MPa, 50 km/h to rest in 3 s, rolling radius 0.318 m
    assert stop.result["time"][-1] == pytest.approx(3.0)
    # the spec: 720 N turns unstable below about 125 rpm
    assert stop.critical_rpm == pytest.approx(125.0, abs=1.0)
    assert math.isfinite(stop.onset_rpm), "the envelope never started to grow"
    assert abs(stop.onset_rpm - stop.critical_rpm) <= STOP_ONSET_TOL * stop.critical_rpm, \
        stop.summary()
    # the envelope decays before the onset and grows after it, following the eigenvalues
    c, g, lin = stop.env_t, stop.env_growth, stop.linear_growth
    settled = c > 0.5
    assert np.max(np.abs(g[settled] - lin[settled])) < 0.1
    files = stop_and_drag.write_stop_files(stop, tmp_path)
    assert [f.name for f in files] == ["stop.csv", "stop_envelope.csv", "stop.png"]
    assert files[0].read_text().splitlines()[0].startswith("time_s,disc_speed_rpm,a_y1")
    assert files[2].stat().st_size > 10_000


def test_drag_sweep_onset_and_growth_rates(runner, tmp_path):
    from harness.analysis import braking as system
    from harness.presentation import stop_and_drag

    sweep = system.run_drag_sweep(runner, pressure=2e6, rpms=(25.0, 100.0, 150.0), duration=1.2, p=DEFAULT)
    low, mid, high = sweep.points
    # 25 rpm ends in the stick-slip limit cycle: flagged, and left out of the onset
    assert low.stick_fraction > 0 and low.n_unstable > 0
    for pt in (mid, high):
        assert pt.stick_fraction == 0
        assert abs(pt.growth - pt.linear_growth) < GROWTH_TOL, pt
        assert pt.frequency == pytest.approx(77.4, abs=0.5)
    assert mid.growth > 0 > high.growth
    assert abs(sweep.onset_rpm - sweep.critical_rpm) <= ONSET_TOL * sweep.critical_rpm, sweep.summary()
    csv, png = stop_and_drag.write_drag_files(sweep, tmp_path)
    assert len(csv.read_text().splitlines()) == 4 and png.stat().st_size > 5_000


def _growing_sine_moments(a, b, g, w):
    """Mean and mean square of exp(g t) sin(w t) over [a, b], in closed form."""
    def prim_exp_sin(k, t):        # integral of exp(k t) sin(w t)
        return np.exp(k * t) * (k * np.sin(w * t) - w * np.cos(w * t)) / (k * k + w * w)

    def prim_exp_cos(k, t, v):     # integral of exp(k t) cos(v t)
        return np.exp(k * t) * (k * np.cos(v * t) + v * np.sin(v * t)) / (k * k + v * v)

    mean = (prim_exp_sin(g, b) - prim_exp_sin(g, a)) / (b - a)
    # sin^2 = (1 - cos 2wt) / 2
    k = 2 * g
    square = ((np.exp(k * b) - np.exp(k * a)) / k
              - (prim_exp_cos(k, b, 2 * w) - prim_exp_cos(k, a, 2 * w))) / (2 * (b - a))
    return mean, square


def test_envelope_of_a_growing_sine():
    """metrics.envelope is the RMS about the mean over [c - window/2, c + window/2), and its
    log slope (metrics.envelope_rate, .envelope_rate_series) is the growth rate, exactly
    for whole periods per window."""
    from harness.analysis import metrics

    g, f, dt = 5.0, 77.0, 1e-5
    w = 2 * np.pi * f
    t = np.arange(0.0, 1.0 + dt / 2, dt)
    x = np.exp(g * t) * np.sin(w * t)
    window = 0.04
    c, r = metrics.envelope(t, x, window, 0.005)
    assert c[0] == pytest.approx(window / 2) and c[-1] <= 1.0 - window / 2 + 1e-12
    for k in (0, 37, len(c) - 1):
        mean, square = _growing_sine_moments(c[k] - window / 2, c[k] + window / 2, g, w)
        assert r[k] == pytest.approx(np.sqrt(square - mean ** 2), rel=2e-4), k
    # a sine of 1300 samples per period (76.9 Hz): windows of three whole periods one
    # period apart hold the same samples scaled by exp(g * period)
    period = 1300 * dt
    x = np.exp(g * t) * np.sin(2 * np.pi * t / period)
    c3, r3 = metrics.envelope(t, x, 3 * period, period)
    assert len(c3) == 74
    np.testing.assert_allclose(r3[1:] / r3[:-1], np.exp(g * period), rtol=1e-9)
    assert metrics.envelope_rate(t, x, window=3 * period, step=period) == pytest.approx(g, rel=1e-9)
    cs, gs = metrics.envelope_rate_series(t, x, window=3 * period, span=0.2, step=period)
    np.testing.assert_allclose(gs, g, rtol=1e-9)
    assert metrics.growth_rate(t, np.exp(-2.0 * t) * np.sin(w * t)) == pytest.approx(-2.0, abs=0.01)


def test_stop_inputs_and_critical_speed_edges():
    from harness.analysis import braking as system
    from harness.analysis.boundary import critical_speed

    sig = system.stop_signals(2e6, 50.0, 3.0, 0.318, stop_time=4.0)
    assert sig["disc_speed"][0] == pytest.approx(50 / 3.6 / 0.318)
    assert sig["disc_speed"][0] / RPM == pytest.approx(417.0, abs=1.0)
    assert list(sig["time"]) == [0.0, 3.0, 4.0] and sig["disc_speed"][-1] == 0.0
    for bad in (dict(pressure=-1.0), dict(duration=0.0), dict(v0_kmh=math.nan)):
        with pytest.raises(ValueError):
            system.stop_signals(**bad)
    assert critical_speed(100.0, p=DEFAULT) == 0.0          # stable at every speed
    assert critical_speed(1e5, rpm_max=500.0, p=DEFAULT) == math.inf  # unstable over the whole range
    assert math.isnan(system.first_upward_crossing([0, 1, 2], [-1.0, -0.5, -0.1]))
    assert system.first_upward_crossing([0, 1, 2], [-1.0, -0.5, 0.5]) == pytest.approx(1.5)


def test_cli_stop_rejects_bad_pressure_and_drag_runs(fmu_path, tmp_path):
    base = [sys.executable, "-m", "harness"]
    proc = subprocess.run(base + ["stop", "--fmu", str(fmu_path), "--pressure", "-1",
                                  "--output-dir", str(tmp_path)], capture_output=True, text=True,
                          cwd=REPO)
    assert proc.returncode == 2 and "--pressure must be > 0 MPa, got -1" in proc.stderr
    proc = subprocess.run(base + ["drag", "--fmu", str(fmu_path), "--speeds", "150", "--duration",
                                  "0.6", "--output-dir", str(tmp_path)], capture_output=True,
                          text=True, cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    assert "150.0 rpm: envelope growth" in proc.stdout and (tmp_path / "drag.csv").is_file()


# --------------------------------------------------------------------------- vehicle FMU

def test_vehicle_fmu_validates_and_stops_like_the_analytic_solution(vehicle_fmu):
    from fmpy import simulate_fmu
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(vehicle_fmu)) == []
    T, m, J, r, fr, v0 = 60.0, 30.0, 1.0, 0.318, 0.01, 50 / 3.6
    res = simulate_fmu(str(vehicle_fmu), stop_time=3.5, step_size=1e-3, output_interval=1e-3,
                       start_values={"brake_torque": T, "driver_pressure": 1.5e6})
    J_eq = J + m * r * r
    alpha = (T + fr * m * 9.80665 * r) / J_eq
    t_stop = v0 / r / alpha
    i = int(np.argmax(res["stopped"] > 0))
    assert res["time"][i - 1] < t_stop <= res["time"][i] + 1e-12
    assert res["distance"][-1] == pytest.approx(v0 * t_stop / 2, rel=1e-9)
    mid = np.isclose(res["time"], 1.0)
    assert res["disc_speed"][mid][0] == pytest.approx(v0 / r - alpha * 1.0, rel=1e-9)
    assert res["deceleration"][mid][0] == pytest.approx(alpha * r, rel=1e-9)
    # first-order hydraulics, tau = 10 ms
    assert res["brake_pressure"][mid][0] == pytest.approx(1.5e6, rel=1e-9)
    k = np.isclose(res["time"], 0.01)
    assert res["brake_pressure"][k][0] == pytest.approx(1.5e6 * (1 - math.exp(-1)), rel=1e-6)
    assert res["vehicle_speed"][-1] == 0.0
    assert res["adhesion_utilization"][mid][0] == pytest.approx(alpha * r / 9.80665, rel=1e-9)


def test_vehicle_fmu_rejects_invalid_parameter(vehicle_fmu):
    from fmpy import simulate_fmu

    with pytest.raises(Exception):
        simulate_fmu(str(vehicle_fmu), stop_time=0.01, step_size=1e-3, output_interval=1e-3,
                     start_values={"mass": -1.0})


# --------------------------------------------------------------------------- closed loop

@pytest.fixture(scope="module")
def loop(fmu_path, vehicle_fmu, tmp_path_factory):
    """The first second of the stop, three ways (the whole stop three ways costs ~20 s CPU)."""
    from harness.simulation import closed_loop

    from harness.simulation import importers

    ways = ("master", "container", "ssp") + (("libcosim",) if importers.libcosim_available()[0] else ())
    return closed_loop.run_three_ways(fmu_path, vehicle_fmu, tmp_path_factory.mktemp("loop"),
                                      stop_time=1.0, step=1e-4, ways=ways)


@pytest.fixture(scope="module")
def full_stop(fmu_path, vehicle_fmu, tmp_path_factory):
    """The whole closed-loop stop (3.5 s) with the harness master only."""
    from harness.simulation import closed_loop

    return closed_loop.run_three_ways(fmu_path, vehicle_fmu, tmp_path_factory.mktemp("stop"),
                                      stop_time=3.5, step=1e-4, ways=("master",))


def test_closed_loop_three_ways_agree(loop):
    assert {"master", "container", "ssp"} <= set(loop.results)
    n = len(loop.results["master"])
    assert n == 10001 and all(len(loop.results[w]) == n for w in ("container", "ssp"))
    for key in ("container vs master", "ssp vs master"):
        agreement = loop.agreement[key]
        assert agreement.worst_rel <= LOOP_TOL, f"{key}: {agreement.summary()}"
    res = loop.results["master"]
    assert np.max(np.abs(res["a_y1"])) > 10 and res["vehicle_speed"][-1] < 0.8 * res["vehicle_speed"][0]


def test_closed_loop_libcosim_runs_the_ssp_alike(loop):
    """A fourth, independent master: libcosim reads the SSP (variant without system
    connectors) and co-simulates it; its sums differ from fmpy's in the last bits only."""
    from harness.simulation import importers

    ok, why = importers.libcosim_available()
    if not ok:
        pytest.skip(why)
    assert len(loop.results["libcosim"]) == 10000  # libcosim's observer: t = 0 .. 1 s - h
    agreement = loop.agreement["libcosim vs master"]
    assert agreement.worst_rel <= IMPORTER_TOL, agreement.summary()


def test_closed_loop_is_physically_closed(full_stop):
    """The vehicle is stopped by the brake FMU's torque: angular momentum balance."""
    from harness.simulation import closed_loop

    loop = full_stop
    res = loop.results["master"]
    t, w, T = res["time"], res["disc_speed"], res["brake_torque"]
    J_eq = 1.0 + 30.0 * 0.318 ** 2
    T_rr = 0.01 * 30.0 * 9.80665 * 0.318
    rolling = w > 0
    k = int(np.argmax(~rolling))  # first sample at rest
    assert 2.5 < t[k] < 3.5, "the brake torque did not stop the vehicle in about 3 s"
    # Jacobi: the vehicle integrates the torque sampled at the start of each step
    impulse = np.sum(T[:k - 1] + T_rr) * loop.step
    assert J_eq * (w[0] - w[k - 1]) == pytest.approx(impulse, rel=1e-9)
    t_on, rpm, crit = closed_loop.onset(res, DEFAULT)
    assert abs(rpm - crit) <= ONSET_TOL * crit, (t_on, rpm, crit)


def test_ssp_and_container_validate(loop, tmp_path):
    from fmpy.validation import validate_fmu
    from harness.simulation import ssp

    assert ssp.validate_ssp(loop.files["ssp"]) == []
    if "ssp_libcosim" in loop.files:
        assert ssp.validate_ssp(loop.files["ssp_libcosim"]) == []
    assert validate_fmu(str(loop.files["container"])) == []
    # the check can fail: a connector that is not a variable and a schema violation
    bad = tmp_path / "bad.ssp"
    with zipfile.ZipFile(loop.files["ssp"]) as zin, zipfile.ZipFile(bad, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "SystemStructure.ssd":
                data = data.replace(b'endConnector="brake_torque"/>',
                                    b'endConnector="no_such_input"/>', 1)
                data = data.replace(b'kind="output"', b'kind="sideways"', 1)
            zout.writestr(item, data)
    problems = ssp.validate_ssp(bad)
    assert any("schema" in p for p in problems), problems
    assert any("no_such_input" in p for p in problems), problems


# --------------------------------------------------------------------------- importers

IMPORTER_START = {"brake_pressure": 1000.0 / 3.6e-4, "disc_speed": 150.0 * RPM}  # unstable case


@pytest.fixture(scope="module")
def fmpy_reference(fmu_path):
    from harness.simulation import importers

    return importers.run_fmpy(fmu_path, IMPORTER_START, 0.3, 1e-4)


def _check(res, ref):
    from harness.simulation import importers

    assert len(res) >= 3000
    worst = importers.compare(res, ref)
    assert max(worst.values()) <= IMPORTER_TOL, worst
    assert np.max(np.abs(ref["a_y1"])) > 100  # a non-trivial signal was compared


def test_importer_libcosim(fmu_path, fmpy_reference):
    from harness.simulation import importers

    ok, why = importers.libcosim_available()
    if not ok:
        pytest.skip(why)
    _check(importers.run_libcosim(fmu_path, IMPORTER_START, 0.3, 1e-4), fmpy_reference)


def test_importer_container(fmu_path, fmpy_reference, tmp_path):
    from harness.simulation import importers

    _check(importers.run_container(fmu_path, IMPORTER_START, 0.3, 1e-4, workdir=tmp_path),
           fmpy_reference)


def test_importer_c_host(fmu_path, fmpy_reference, tmp_path):
    from harness.simulation import importers

    if shutil.which("cc") is None and shutil.which("gcc") is None:
        pytest.skip("no C compiler (cc/gcc) on PATH to build harness/simulation/c_host/fmi2_cs_host.c")
    try:
        importers.libpython()
    except FileNotFoundError as exc:
        pytest.skip(str(exc))
    _check(importers.run_c_host(fmu_path, IMPORTER_START, 0.3, 1e-4, workdir=tmp_path),
           fmpy_reference)


def test_importers_agree_beyond_one_second(fmu_path, tmp_path):
    from harness.simulation import importers

    if shutil.which("cc") is None and shutil.which("gcc") is None:
        pytest.skip("no C compiler (cc/gcc) on PATH to build harness/simulation/c_host/fmi2_cs_host.c")
    ref = importers.run_c_host(fmu_path, IMPORTER_START, 1.2, 1e-4, workdir=tmp_path)
    res = importers.run_fmpy(fmu_path, IMPORTER_START, 1.2, 1e-4)
    worst = importers.compare(res, ref)
    assert max(worst.values()) <= IMPORTER_TOL, worst


def test_cli_vehicle_runs_all_ways(fmu_path, vehicle_fmu, tmp_path):
    proc = subprocess.run([sys.executable, "-m", "harness", "vehicle", "--fmu", str(fmu_path),
                           "--vehicle-fmu", str(vehicle_fmu), "--stop-time", "0.2",
                           "--output-dir", str(tmp_path)], capture_output=True, text=True, cwd=REPO)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "container vs master: worst relative difference 0" in proc.stdout
    assert "ssp vs master: worst relative difference 0" in proc.stdout
    assert ": valid" in proc.stdout
    for name in ("BrakingQuarterVehicle.ssp", "BrakingQuarterVehicle_container.fmu",
                 "closed_loop_master.csv", "closed_loop.png"):
        assert (tmp_path / name).is_file(), name
    # every column with its unit, as history's result.csv (vehicle_speed is m/s, the figure km/h)
    header = (tmp_path / "closed_loop_master.csv").read_text().split("\n", 1)[0]
    assert header == ("time[s],vehicle_speed[m/s],disc_speed[rad/s],distance[m],brake_torque[N.m],"
                      "a_y1[m/s2],y1[m],v_y1[m/s]")
