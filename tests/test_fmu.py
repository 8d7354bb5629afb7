"""The FMU through fmpy: model description, physics, convergence, state handling, bad input."""
from __future__ import annotations

import math
import zipfile
from xml.etree import ElementTree as ET

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from discbrake7dof import physics
from discbrake7dof.physics import DEFAULT, RPM
from harness.analysis import metrics, scipy_reference as reference
from harness.paper import PAPER_CASES
from harness.simulation.fmu import FMURunError, operating_point_start_values

Y_SIGNALS = ("a_y1", "a_y2", "a_yc")


def same(a, b) -> bool:
    """Bit-identical structured results (NaN equal to NaN)."""
    return a.dtype == b.dtype and all(np.array_equal(a[n], b[n], equal_nan=True) for n in a.dtype.names)


def op(F, rpm, **extra):
    sv = operating_point_start_values(F=F, rpm=rpm, p=DEFAULT)
    sv.update(extra)
    return sv


# ---------------------------------------------------------------------------- model description

def test_model_description_validates_clean(fmu_path):
    assert validate_fmu(str(fmu_path)) == []


def test_units_display_units_and_interface_names(fmu_path):
    md = read_model_description(str(fmu_path))
    v = {x.name: x for x in md.modelVariables}
    for name in ("brake_pressure", "disc_speed"):
        assert v[name].causality == "input"
    assert (v["brake_pressure"].unit, v["brake_pressure"].displayUnit) == ("Pa", "MPa")
    assert (v["disc_speed"].unit, v["disc_speed"].displayUnit) == ("rad/s", "rpm")
    expected_outputs = ([f"a_{q}" for q in physics.COORDINATES] + list(physics.COORDINATES)
                        + [f"v_{q}" for q in physics.COORDINATES]
                        + ["Ff1", "Ff2", "mu1", "mu2", "clamp_force", "brake_torque"])
    for name in expected_outputs:
        assert v[name].causality == "output", name
    for name in ("m1 m2 mc md k1 k2 k3 k4 k5 k6 c1 c2 c3 c4 c5 c6 mu_c delta_mu omega_s delta "
                 "R_E A_piston").split():
        assert v[name].causality == "parameter"
        assert float(v[name].start) == pytest.approx(getattr(DEFAULT, name), rel=1e-15)
    assert v["omega_s"].unit == "rad/s"
    assert float(v["omega_s"].start) == pytest.approx(257.75876 * RPM)
    for x in md.modelVariables:
        assert x.description, x.name
        if x.type == "Real":
            assert x.unit, x.name
    units = {u.name: u for u in md.unitDefinitions}
    assert {d.name for d in units["Pa"].displayUnits} >= {"MPa", "bar"}
    rpm = {d.name: d for d in units["rad/s"].displayUnits}["rpm"]
    assert rpm.factor == pytest.approx(60 / (2 * math.pi))
    de = md.defaultExperiment
    assert (float(de.startTime), float(de.stopTime), float(de.stepSize)) == (0.0, 3.0, 1e-4)
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    with zipfile.ZipFile(fmu_path) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    n_outputs = len(root.find("ModelStructure/Outputs"))
    assert len(root.find("ModelStructure/InitialUnknowns")) == n_outputs


# ---------------------------------------------------------------------------- physics through the FMU

def test_first_row_holds_the_initial_outputs(runner):
    F, rpm = 1000.0, 150.0
    r = runner.run(op(F, rpm), stop_time=0.01, output_interval=1e-3)
    first = r[0]
    assert first["time"] == 0.0
    assert first["clamp_force"] == pytest.approx(F)
    assert first["a_x1"] == pytest.approx(-F / DEFAULT.m1)
    assert first["a_x2"] == pytest.approx(F / DEFAULT.m2)
    mu = physics.stribeck_mu(rpm * RPM, DEFAULT)
    assert first["Ff1"] == pytest.approx(F * mu) and first["mu1"] == pytest.approx(mu)
    assert first["a_y1"] == pytest.approx(F * mu / DEFAULT.m1)
    assert first["brake_torque"] == pytest.approx(2 * F * mu * DEFAULT.R_E)


def test_stable_case_decays_to_the_equilibrium_of_eq9(runner):
    F, rpm = 500.0, 150.0
    r = runner.run(op(F, rpm), stop_time=3.0, output_interval=1e-4,
                   outputs=["y1", "y2", "yc", "x1", "x2", "xc", "xd", "v_y1"])
    ze = physics.equilibrium(F, rpm * RPM, DEFAULT)
    late = r["time"] >= 2.5
    for k, q in enumerate(("y1", "y2", "yc", "x1", "x2")):
        assert np.mean(r[q][late]) == pytest.approx(ze[k], rel=5e-3), q
    assert r["x1"][-1] == pytest.approx(ze[3], rel=1e-9)
    assert abs(r["v_y1"][late]).max() < 0.02 * abs(r["v_y1"]).max()


def test_start_at_equilibrium_stays_there(runner):
    F, rpm = 500.0, 150.0
    r = runner.run(op(F, rpm, start_at_equilibrium=True), stop_time=0.5, output_interval=1e-3,
                   outputs=["y1", "yc", "x1", "a_y1", "a_x1"])
    ze = physics.equilibrium(F, rpm * RPM, DEFAULT)
    assert np.allclose(r["y1"], ze[0], rtol=1e-9)
    assert np.allclose(r["yc"], ze[2], rtol=1e-9)
    assert np.allclose(r["x1"], ze[3], rtol=1e-9)
    assert abs(r["a_y1"]).max() < 1e-6 and abs(r["a_x1"]).max() < 1e-6


@pytest.mark.parametrize("case", PAPER_CASES, ids=lambda c: c.name)
def test_symmetry_xc_xd_stay_zero_and_linings_move_alike(runner, case):
    r = runner.run(op(case.F, case.rpm), stop_time=1.0, output_interval=1e-4,
                   outputs=["x1", "x2", "xc", "xd", "y1", "y2", "a_xc", "a_xd"])
    scale = abs(r["x1"]).max()
    assert abs(r["xc"]).max() <= 1e-12 * scale and abs(r["xd"]).max() <= 1e-12 * scale
    assert abs(r["a_xc"]).max() <= 1e-9 and abs(r["a_xd"]).max() <= 1e-9
    assert np.allclose(r["x2"], -r["x1"], rtol=1e-12, atol=1e-18)
    assert np.array_equal(r["y1"], r["y2"])


def test_brake_torque_of_an_asymmetric_brake_on_every_row(runner):
    """m2 != m1: the linings move differently, so a lining's force counted twice shows."""
    assert DEFAULT.m1 != 0.45
    r = runner.run(op(1000.0, 150.0, m2=0.45), stop_time=1.0, output_interval=1e-4,
                   outputs=["Ff1", "Ff2", "brake_torque"])
    assert len(r) == 10001
    assert np.max(np.abs(r["Ff1"] - r["Ff2"])) > 1.0  # N: the two linings really differ
    expected = [physics.brake_torque(f1, f2, DEFAULT) for f1, f2 in zip(r["Ff1"], r["Ff2"])]
    assert np.array_equal(r["brake_torque"], expected)
    assert physics.brake_torque(100.0, 50.0, DEFAULT) == pytest.approx(150.0 * 0.118)


def test_reverse_rotation_mirrors_the_tangential_motion(runner):
    fwd = runner.run(op(1000.0, 150.0), stop_time=0.5, output_interval=1e-4, outputs=["a_y1", "x1"])
    rev = runner.run(op(1000.0, -150.0), stop_time=0.5, output_interval=1e-4, outputs=["a_y1", "x1"])
    assert np.allclose(rev["a_y1"], -fwd["a_y1"], rtol=1e-9, atol=1e-9)
    assert np.array_equal(rev["x1"], fwd["x1"])


def test_zero_speed_sticks_without_chatter(runner):
    r = runner.run(op(700.0, 0.0), stop_time=0.5, output_interval=1e-4,
                   outputs=["a_y1", "a_y2", "a_yc", "v_y1", "stuck1", "stuck2", "Ff1", "a_x1"])
    assert np.all(r["stuck1"] == 1) and np.all(r["stuck2"] == 1)
    assert np.all(r["a_y1"] == 0.0) and np.all(r["v_y1"] == 0.0)
    assert np.all(np.isfinite(r["a_x1"])) and np.all(r["Ff1"] == 0.0)


# ---------------------------------------------------------------------------- accuracy and convergence

@pytest.fixture(scope="module")
def references():
    """Converged scipy solutions (DOP853, rtol 1e-10, located stick/slip) of the paper's cases."""
    return {c.name: reference.solve(c.F, c.rpm, stop_time=c.stop_time, output_interval=1e-4, p=DEFAULT)
            for c in PAPER_CASES}


@pytest.fixture(scope="module")
def fmu_runs(runner):
    """The paper's cases through the FMU at communication steps 1e-5, 1e-4 and 1e-3 s."""
    out = {}
    for c in PAPER_CASES:
        for dt in (1e-5, 1e-4, 1e-3):
            out[c.name, dt] = runner.run(op(c.F, c.rpm), stop_time=c.stop_time, output_interval=dt,
                                         outputs=list(Y_SIGNALS) + ["stuck1"])
    return out


def late_metrics(t, x):
    w = t >= t[-1] - 0.5 - 1e-9
    return metrics.rms(x[w]), metrics.dominant_frequency(t[w], x[w])


@pytest.mark.parametrize("case", PAPER_CASES, ids=lambda c: c.name)
def test_fmu_matches_converged_scipy_solution(case, fmu_runs, references):
    ref = references[case.name]
    fmu = fmu_runs[case.name, 1e-4]
    assert np.allclose(fmu["time"], ref["time"])
    for s in Y_SIGNALS:
        r_fmu, f_fmu = late_metrics(fmu["time"], fmu[s])
        r_ref, f_ref = late_metrics(ref["time"], ref[s])
        assert r_fmu == pytest.approx(r_ref, rel=0.01), s
        assert f_fmu == pytest.approx(f_ref, rel=0.01), s
    if case.name == "paper_150rpm_500N":  # stable: pointwise over the whole run
        for s in Y_SIGNALS:
            assert metrics.normalized_rms_error(fmu[s], ref[s]) < 0.005, s


def test_unstable_cases_end_in_a_stick_slip_limit_cycle_near_78_hz(fmu_runs):
    for c in PAPER_CASES[1:]:
        r = fmu_runs[c.name, 1e-4]
        late = r["time"] >= 2.5
        stuck = r["stuck1"][late]
        onsets = np.count_nonzero(np.diff(stuck) == 1)
        assert stuck.mean() > 0.01  # the linings stick for part of every cycle:
        assert onsets >= 0.9 * 78 * 0.5  # one stick phase per cycle of the ~78 Hz mode
        assert 76.0 < late_metrics(r["time"], r["a_y1"])[1] < 80.0
    stable = fmu_runs["paper_150rpm_500N", 1e-4]
    assert stable["stuck1"].max() == 0


@pytest.mark.parametrize("case", PAPER_CASES, ids=lambda c: c.name)
def test_results_independent_of_communication_step(case, fmu_runs):
    base = {s: late_metrics(fmu_runs[case.name, 1e-4]["time"], fmu_runs[case.name, 1e-4][s])
            for s in Y_SIGNALS}
    for dt in (1e-5, 1e-3):
        r = fmu_runs[case.name, dt]
        assert r["time"][-1] == pytest.approx(case.stop_time)
        for s in Y_SIGNALS:
            rms, f = late_metrics(r["time"], r[s])
            assert rms == pytest.approx(base[s][0], rel=0.01), (dt, s)
            assert f == pytest.approx(base[s][1], rel=0.01), (dt, s)


def test_accuracy_check_detects_a_5_percent_stiffness_change(runner, references):
    """The same metrics reject a model with k2 + 5 % (the check can fail).

    The limit cycle hardly depends on k2 (it is the caliper on k6, near 78 Hz), so the
    stable case is the one that shows it: its pointwise error grows far past 0.5 %.
    """
    c = PAPER_CASES[0]
    r = runner.run(op(c.F, c.rpm, k2=1.05 * DEFAULT.k2), stop_time=c.stop_time,
                   output_interval=1e-4, outputs=list(Y_SIGNALS))
    ref = references[c.name]
    assert max(metrics.normalized_rms_error(r[s], ref[s]) for s in Y_SIGNALS) > 0.05


# ---------------------------------------------------------------------------- FMU state, reset, instances

def _slave(fmu_path_dir, md, name):
    s = FMU2Slave(guid=md.guid, unzipDirectory=fmu_path_dir, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName=name)
    s.instantiate()
    return s


@pytest.fixture(scope="module")
def low_level(runner):
    """(unzip dir, model description, {name: value reference})."""
    md = runner.model_description
    return runner.unzipdir, md, {v.name: v.valueReference for v in md.modelVariables}


def _start(s, vr, F, rpm, **params):
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    sv = op(F, rpm, **params)
    s.setReal([vr[k] for k in sv], list(sv.values()))
    s.exitInitializationMode()


def _steps(s, vr, t, n, dt, names=("a_y1", "a_yc", "y1", "x1")):
    rows = []
    for _ in range(n):
        s.doStep(currentCommunicationPoint=t, communicationStepSize=dt)
        t += dt
        rows.append(s.getReal([vr[k] for k in names]))
    return t, np.array(rows)


def test_state_rollback_replays_bit_identically(low_level):
    unzip, md, vr = low_level
    s = _slave(unzip, md, "rollback")
    try:
        _start(s, vr, 1000.0, 15.0)  # sticks and slips: modes are part of the state
        t, _ = _steps(s, vr, 0.0, 3000, 1e-4)
        state = s.getFMUstate()
        t1, first = _steps(s, vr, t, 2000, 1e-4)
        s.setFMUstate(state)
        _, again = _steps(s, vr, t, 2000, 1e-4)
        assert np.array_equal(first, again)
        blob = s.serializeFMUstate(state)
        restored = s.deSerializeFMUstate(blob)
        s.setFMUstate(restored)
        _, third = _steps(s, vr, t, 2000, 1e-4)
        assert np.array_equal(first, third)
        s.freeFMUstate(state)
        s.freeFMUstate(restored)
    finally:
        s.terminate()
        s.freeInstance()


def test_rollback_with_changing_inputs_replays_live_stability_bit_identically(low_level):
    """Inputs change every step (a drive cycle): the live eigenvalue outputs replay exactly too."""
    unzip, md, vr = low_level
    names = ("a_y1", "growth_rate", "unstable_frequency", "y1")

    def ramp(s, t0, n):
        rows = []
        t = t0
        for k in range(n):
            s.setReal([vr["brake_pressure"], vr["disc_speed"]], [1.5e6 + 2e8 * t, 12.0 - 20.0 * t])
            s.doStep(currentCommunicationPoint=t, communicationStepSize=1e-4)
            t += 1e-4
            rows.append(s.getReal([vr[x] for x in names]))
        return t, np.array(rows)

    s = _slave(unzip, md, "rollback_ramp")
    try:
        _start(s, vr, 500.0, 100.0)
        t, _ = ramp(s, 0.0, 300)
        state = s.getFMUstate()
        _, first = ramp(s, t, 300)
        s.setFMUstate(state)
        _, again = ramp(s, t, 300)
        assert np.array_equal(first, again)
        assert len(np.unique(first[:, 1])) > 100  # the growth rate really was recomputed
        s.freeFMUstate(state)
    finally:
        s.terminate()
        s.freeInstance()


def test_live_stability_is_formed_when_read(low_level):
    """With inputs that change every step, the live eigenvalues are formed only when a host
    reads them: read every 25th step (and across a saved/restored state) they equal those of
    a host that reads them every step, and the eigenvalues of the Jacobian at those inputs;
    the motion is the same whatever is read."""
    from discbrake7dof import stability
    from discbrake7dof.physics import DEFAULT, RPM

    unzip, md, vr = low_level
    live = ("growth_rate", "unstable_frequency")

    def inputs(k):
        return 1.5e6 + 2e4 * k, (120.0 - 0.2 * k) * RPM

    def run(name, every):
        s = _slave(unzip, md, name)
        rows, motion = {}, []
        try:
            _start(s, vr, 500.0, 120.0)
            state = None
            for k in range(200):
                s.setReal([vr["brake_pressure"], vr["disc_speed"]], list(inputs(k)))
                s.doStep(currentCommunicationPoint=k * 1e-4, communicationStepSize=1e-4)
                motion.append(s.getReal([vr["a_y1"], vr["x1"]]))
                if k == 80:
                    state = s.getFMUstate()  # pending eigenvalues are part of the state
                if k == 120:
                    s.setFMUstate(state)
                    s.freeFMUstate(state)
                if k % every == 0:
                    rows[k] = (*s.getReal([vr[n] for n in live]), *s.getInteger([vr["n_unstable"]]))
        finally:
            s.terminate()
            s.freeInstance()
        return rows, np.array(motion)

    eager, motion_e = run("live_eager", 1)
    lazy, motion_l = run("live_lazy", 25)
    assert np.array_equal(motion_e, motion_l)
    assert set(lazy) == set(range(0, 200, 25))
    for k, (g, f, n) in lazy.items():
        assert (g, f) == pytest.approx(eager[k][:2], rel=1e-9, abs=1e-9) and n == eager[k][2]
        pressure, omega = inputs(k)  # the inputs of that step
        cold = stability.live_outputs(pressure * DEFAULT.A_piston, omega, DEFAULT)
        assert (n, g, f) == pytest.approx(cold, rel=1e-9, abs=1e-9)


def test_reset_returns_to_a_fresh_instance(runner):
    a = runner.run(op(1000.0, 150.0, k2=8e5), stop_time=0.2, output_interval=1e-4)
    b = runner.run(op(1000.0, 150.0, k2=8e5), stop_time=0.2, output_interval=1e-4)
    c = runner.run(op(1000.0, 150.0), stop_time=0.2, output_interval=1e-4)
    assert same(a, b)  # runs after reset repeat exactly
    d = runner.run(op(1000.0, 150.0), stop_time=0.2, output_interval=1e-4)
    assert not np.array_equal(a["a_y1"], c["a_y1"])
    assert same(c, d)  # no parameter survives a reset


def test_two_instances_in_one_process_are_independent(low_level):
    unzip, md, vr = low_level
    solo = {}
    for key, (F, rpm) in {"a": (1000.0, 150.0), "b": (500.0, 15.0)}.items():
        s = _slave(unzip, md, f"solo_{key}")
        _start(s, vr, F, rpm)
        solo[key] = _steps(s, vr, 0.0, 1500, 1e-4)[1]
        s.terminate()
        s.freeInstance()
    a, b = _slave(unzip, md, "inst_a"), _slave(unzip, md, "inst_b")
    try:
        _start(a, vr, 1000.0, 150.0)
        _start(b, vr, 500.0, 15.0)
        ta = tb = 0.0
        ra, rb = [], []
        for _ in range(15):  # interleave the two instances
            ta, x = _steps(a, vr, ta, 100, 1e-4)
            ra.append(x)
            tb, x = _steps(b, vr, tb, 100, 1e-4)
            rb.append(x)
        assert np.array_equal(np.vstack(ra), solo["a"])
        assert np.array_equal(np.vstack(rb), solo["b"])
    finally:
        for s in (a, b):
            s.terminate()
            s.freeInstance()


# ---------------------------------------------------------------------------- bad input

@pytest.mark.parametrize("name", ["brake_pressure", "disc_speed"])
@pytest.mark.parametrize("value", [float("nan"), float("inf"), -float("inf")])
def test_non_finite_input_is_an_fmi_error_naming_the_input(runner, name, value):
    sv = op(500.0, 150.0)
    sv[name] = value
    with pytest.raises(FMURunError, match=name):
        runner.run(sv, stop_time=0.01, output_interval=1e-3)


def test_non_finite_input_during_the_run_is_an_error(runner):
    t = np.array([0.0, 0.005, 0.005, 0.01])
    sig = np.array(list(zip(t, [1e6, 1e6, np.nan, np.nan], [15.0] * 4)),
                   dtype=[("time", float), ("brake_pressure", float), ("disc_speed", float)])
    with pytest.raises(FMURunError, match="brake_pressure"):
        runner.run({}, stop_time=0.01, output_interval=1e-3, input_signals=sig)


@pytest.mark.parametrize("name", ["k2", "mu_c", "R_E", "max_step"])
def test_non_finite_parameter_is_an_error_naming_it(runner, name):
    with pytest.raises(FMURunError, match=name):
        runner.run(op(500.0, 150.0, **{name: float("nan")}), stop_time=0.01, output_interval=1e-3)


@pytest.mark.parametrize("name, value", [("m1", 0.0), ("md", -7.0), ("k3", -1.0), ("c6", -1.0),
                                         ("R_E", 0.0), ("A_piston", -1e-4), ("omega_s", 0.0),
                                         ("max_step", 0.0), ("max_step", 0.01),
                                         ("max_step", 1e-12)])
def test_invalid_parameter_is_an_initialization_error_naming_it(runner, name, value):
    with pytest.raises(FMURunError, match=name):
        runner.run(op(500.0, 150.0, **{name: value}), stop_time=0.01, output_interval=1e-3)
    assert any(name in m and m.startswith("[ERROR]") for m in runner.messages)


def test_negative_pressure_is_released_brake_with_one_warning(runner):
    t = np.array([0.0, 0.01, 0.02])
    sig = np.array(list(zip(t, [-1e5, -2e5, -3e5], [15.0] * 3)),
                   dtype=[("time", float), ("brake_pressure", float), ("disc_speed", float)])
    r = runner.run({}, stop_time=0.02, output_interval=1e-3, input_signals=sig)
    assert np.all(r["clamp_force"] == 0.0) and np.all(r["Ff1"] == 0.0)
    warnings = [m for m in runner.messages if m.startswith("[WARNING]") and "brake_pressure" in m]
    assert len(warnings) == 1


@pytest.mark.parametrize("step", [0.0, -1e-4, float("nan")])
def test_bad_communication_step_is_an_error_status(low_level, step):
    from fmpy.fmi1 import FMICallException

    unzip, md, vr = low_level
    s = _slave(unzip, md, "badstep")
    try:
        _start(s, vr, 500.0, 150.0)
        with pytest.raises(FMICallException) as info:
            s.doStep(currentCommunicationPoint=0.0, communicationStepSize=step)
        assert info.value.status >= 3  # fmi2Error or fmi2Fatal, never OK/Discard
    finally:
        s.freeInstance()


def test_non_finite_state_is_an_error_not_a_truncated_result(runner):
    # F = p * A_piston overflows to inf: the step cannot produce a finite state
    with pytest.raises(FMURunError, match="non-finite"):
        runner.run(op(500.0, 150.0, A_piston=1e300, brake_pressure=1e10), stop_time=0.01,
                   output_interval=1e-3)
