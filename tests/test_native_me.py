"""The native twin's FMI 2.0 and FMI 3.0 Model Exchange interfaces (issue 26), each beside its
Co-Simulation one in the same FMU (the FMI 3.0 build: nat_fmi3.c over the same dbk_me.c): fmpy's CVode integrates the 14 states, the stick-slip is a hybrid system whose
lining modes change in event mode by the CS stepper's rules.

* ME agrees with CS on the paper's three cases (Figs. 4-9): RMS(ME - CS) / RMS(CS) of y1,
  v_y1, a_y1 and a_x1 over the whole 3 s (the stick-slip limit cycles included) at the ME
  tolerance the harness uses (fmu.ME_RELATIVE_TOLERANCE);
* the host's events are the CS stepper's stick/slip transitions (no chattering, FMPy #399);
* an event update that sticks a lining sets its speed to the disc surface's and says so
  (valuesOfContinuousStatesChanged), its event indicators then start off zero (hysteresis);
* calls out of the ME state machine's order, wrong array sizes, non-finite states, event
  indicators before initialization are refused with the reason logged and change nothing;
* fmpy's validation finds nothing in the description with both interfaces;
* the FMI 3.0 ME run equals the FMI 2.0 ME run (bit for bit) on the paper's three cases.
The tests of the ME calls run on both builds (one FMI 3.0 build per module).
"""
from __future__ import annotations

import ctypes
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from discbrake7dof import physics, stepper
from refusals import refused
from harness.paths import REPO
from harness.building import native_build
from harness.simulation.fmu import ME_RELATIVE_TOLERANCE, FMUInstance
from harness.validation import reference_set

REASON = native_build.unavailable_reason()
pytestmark = pytest.mark.skipif(REASON is not None, reason=f"native twin not buildable: {REASON}")

PAPER_CASES = ("paper_150rpm_500N", "paper_150rpm_1000N", "paper_15rpm_500N")
SIGNALS = ("y1", "v_y1", "a_y1", "a_x1")
NX, NZ = 14, 2


class _ME(FMUInstance):
    interface = "me"


class _ME3(FMUInstance):
    """An FMI 3.0 Model Exchange instance (fmpy's FMU3Model) of the FMI 3.0 build."""

    def _instantiate(self):
        from fmpy.fmi3 import FMU3Model

        md = self.model_description
        self.fmu = FMU3Model(guid=md.guid, unzipDirectory=self.unzipdir,
                             modelIdentifier=md.modelExchange.modelIdentifier, instanceName=self.instance_name)
        self.fmu.instantiate(loggingOn=True, logMessage=self._log3)


#: the calls of the tests by FMI version: fmpy's method names and the C function names logged
API = {
    2: dict(update="newDiscreteStates", derivatives="getDerivatives", get_int="getInteger", set_real="setReal",
            get_state="getFMUstate", set_state="setFMUstate", free_state="freeFMUstate",
            serialize="serializeFMUstate", deserialize="deSerializeFMUstate",
            c_update="fmi2NewDiscreteStates", c_derivatives="fmi2GetDerivatives"),
    3: dict(update="updateDiscreteStates", derivatives="getContinuousStateDerivatives", get_int="getInt32",
            set_real="setFloat64", get_state="getFMUState", set_state="setFMUState", free_state="freeFMUState",
            serialize="serializeFMUState", deserialize="deserializeFMUState",
            c_update="fmi3UpdateDiscreteStates", c_derivatives="fmi3GetContinuousStateDerivatives"),
}


class _Calls:
    """inst.fmu with the version's names under one set (API), e.g. f.update() for
    fmi2NewDiscreteStates / fmi3UpdateDiscreteStates (both return needed, ..., valuesChanged, ...)."""

    def __init__(self, fmu, version: int):
        self.fmu, self.version, self.api = fmu, version, API[version]

    def __getattr__(self, name):
        return getattr(self.fmu, self.api.get(name, name))

    def c(self, name: str) -> str:
        return self.api.get("c_" + name) or f"fmi{self.version}{name[0].upper()}{name[1:]}"


def me_instance(path, name="me"):
    md_version = 3 if _fmi_version(path) == 3 else 2
    inst = (_ME3 if md_version == 3 else _ME)(path, name)
    inst.vr = {v.name: v.valueReference for v in inst.model_description.modelVariables}
    inst.calls = _Calls(inst.fmu, md_version)
    return inst


def _fmi_version(path) -> int:
    from fmpy import read_model_description

    return int(read_model_description(str(path)).fmiVersion[0])


@pytest.fixture(params=[2, 3], ids=["fmi2", "fmi3"])
def me_fmu(request) -> Path:
    """The FMI 2.0 build, then the FMI 3.0 build: each with ME beside CS."""
    return request.getfixturevalue("native_fmu" if request.param == 2 else "fmi3_fmu")


def _cs_events(case: reference_set.RefCase) -> np.ndarray:
    """The stick/slip events of the CS stepper (stepper.py, which the twin's C is line for line)
    per 1 ms communication step of the case."""
    op = case.input_profile()
    F = physics.clamp_force(float(op.brake_pressure[0]), case.params())
    Omega = float(op.disc_speed[0])
    it = stepper.StickSlipIntegrator(case.params(), max_step=1e-4)
    it.set_initial([0.0] * 14)
    events = []
    for _ in range(int(round(case.stop_time / case.step_size))):
        n0 = it.n_events
        it.advance(case.step_size, F, Omega)
        events.append(it.n_events - n0)
    return np.asarray(events)


@pytest.fixture(scope="module")
def paper_runs(native_fmu):
    """Per paper case: the ME result on the CS output grid, the ME event times and the CS
    result (fmpy, the same FMU)."""
    from fmpy import simulate_fmu

    runs = {}
    for name in PAPER_CASES:
        case = reference_set.CASES_BY_NAME[name]
        sv, T, h = case.start_values(), case.stop_time, case.step_size
        me = simulate_fmu(str(native_fmu), fmi_type="ModelExchange", solver="CVode",
                          relative_tolerance=ME_RELATIVE_TOLERANCE, stop_time=T, output_interval=h,
                          start_values=sv, output=list(SIGNALS), record_events=True)
        cs = simulate_fmu(str(native_fmu), fmi_type="CoSimulation", stop_time=T, output_interval=h,
                          start_values=sv, output=list(SIGNALS))
        t = me["time"]
        event_times = t[1:][np.diff(t) == 0.0]  # fmpy records an event as a repeated time
        on_grid = me[np.searchsorted(t, cs["time"], side="right") - 1]  # the last row at each time
        runs[name] = (on_grid, event_times, cs, case)
    return runs


@pytest.fixture(scope="module")
def paper_runs3(fmi3_fmu):
    """Per paper case: the FMI 3.0 ME result (CVode, as paper_runs) with its event rows."""
    from fmpy import simulate_fmu

    runs = {}
    for name in PAPER_CASES:
        case = reference_set.CASES_BY_NAME[name]
        runs[name] = simulate_fmu(str(fmi3_fmu), fmi_type="ModelExchange", solver="CVode",
                                  relative_tolerance=ME_RELATIVE_TOLERANCE, stop_time=case.stop_time,
                                  output_interval=case.step_size, start_values=case.start_values(),
                                  output=list(SIGNALS), record_events=True)
    return runs


def nrmse(a, b) -> float:
    return float(np.sqrt(np.mean((a - b) ** 2)) / np.sqrt(np.mean(b ** 2)))


def test_description_has_both_interfaces_and_validates(me_fmu):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    native_fmu = me_fmu
    md = read_model_description(str(native_fmu))
    assert md.coSimulation is not None and md.modelExchange is not None
    assert md.modelExchange.modelIdentifier == md.coSimulation.modelIdentifier
    assert md.numberOfContinuousStates == NX and md.numberOfEventIndicators == NZ
    q = list(physics.COORDINATES)
    assert [(d.variable.name, d.variable.derivative.name) for d in md.derivatives] == \
        [("v_" + n, n) for n in q] + [("a_" + n, "v_" + n) for n in q]
    assert validate_fmu(str(native_fmu)) == []
    if md.fmiVersion.startswith("3"):  # FMI 3.0: the indicators are variables after time
        assert [u.variable.name for u in md.eventIndicators] == ["event_indicator_1", "event_indicator_2"]
        n = len(md.modelVariables)
        assert [u.variable.valueReference for u in md.eventIndicators] == [n - 2, n - 1]


def test_me_agrees_with_cs_on_the_papers_three_cases(paper_runs):
    """Measured at rtol 1e-9: nrmse <= 1.1e-4 (y1, v_y1, a_y1, a_x1, the three cases)."""
    worst = {}
    for name, (me, _, cs, _) in paper_runs.items():
        assert np.array_equal(me["time"], cs["time"])
        for s in SIGNALS:
            worst[name, s] = nrmse(me[s], cs[s])
    assert max(worst.values()) < 1e-3, worst


def test_fmi3_me_equals_fmi2_me_on_the_papers_three_cases(paper_runs, paper_runs3):
    """Measured: the FMI 3.0 ME run's rows (event rows included) are the FMI 2.0 ME run's, bit for
    bit: one dbk_me.c, one state machine (nat_me.c), the same CVode calls."""
    for name, (on_grid, event_times, _, _) in paper_runs.items():
        me3 = paper_runs3[name]
        t = me3["time"]
        assert np.array_equal(t[1:][np.diff(t) == 0.0], event_times), name
        on_grid3 = me3[np.searchsorted(t, on_grid["time"], side="right") - 1]
        for s in SIGNALS:
            assert np.array_equal(on_grid3[s], on_grid[s]), (name, s)


@pytest.mark.parametrize("version", [2, 3], ids=["fmi2", "fmi3"])
def test_me_events_are_the_cs_steppers_transitions(paper_runs, paper_runs3, version):
    """No chattering: the host stops for the stick/slip transitions the CS stepper makes (150 rpm
    / 1000 N: 196 over 3 s, 154 in the limit cycle's last second, two per 78 Hz period), give
    or take two, and for none in the stable case."""
    for name, (_, event_times, _, case) in paper_runs.items():
        if version == 3:
            t = paper_runs3[name]["time"]
            event_times = t[1:][np.diff(t) == 0.0]
        cs = _cs_events(case)
        last = event_times > case.stop_time - 1.0
        assert abs(event_times.size - int(cs.sum())) <= 2, (name, event_times.size, int(cs.sum()))
        assert abs(int(last.sum()) - int(cs[-1000:].sum())) <= 2, name
        if case.kind == "limit_cycle":
            assert cs[-1000:].sum() > 100  # the case does reach stick-slip
        else:
            assert event_times.size == 0


def _to_continuous_time(inst, F=500.0, rpm=15.0):
    f, vr = inst.calls, inst.vr
    if f.version == 2:
        f.setupExperiment(startTime=0.0)
    f.set_real([vr["brake_pressure"], vr["disc_speed"]], [F / 3.6e-4, rpm * physics.RPM])
    if f.version == 2:
        f.enterInitializationMode()
    else:
        f.enterInitializationMode(startTime=0.0)
    f.exitInitializationMode()
    for _ in range(5):
        if not f.update()[0]:
            break
    f.enterContinuousTimeMode()
    return f


def _array(n, values=None):
    a = (ctypes.c_double * n)()
    for i, v in enumerate(values or ()):
        a[i] = v
    return a


def test_a_lining_that_sticks_gets_the_disc_speed_and_its_indicator_starts_off_zero(me_fmu):
    inst = me_instance(me_fmu)
    try:
        f = _to_continuous_time(inst)
        Omega, R_E = 15.0 * physics.RPM, physics.DEFAULT.R_E
        x = _array(NX)
        f.getContinuousStates(x, NX)
        x[7] = Omega * R_E * (1.0 + 1e-6)  # lining 1 just faster than the disc: v_rel < 0
        f.setContinuousStates(x, NX)
        z = _array(NZ)
        f.getEventIndicators(z, NZ)
        assert z[0] < 0.0 < z[1]  # lining 1's forward sliding ended, lining 2 slides on
        f.enterEventMode()
        passes = [f.update() for _ in range(3)]
        assert passes[0][0] and passes[0][3]  # a mode changed; the states changed
        assert not passes[1][0] and passes[1][3] and not passes[2][0]  # settled in one more pass
        f.enterContinuousTimeMode()
        f.getContinuousStates(x, NX)
        assert x[7] == Omega * R_E  # stuck: moving with the disc surface
        assert list(f.get_int([inst.vr["stuck1"], inst.vr["stuck2"]])) == [1, 0]
        dx = _array(NX)
        f.derivatives(dx, NX)
        assert dx[0] == x[7] and dx[7] == 0.0  # y1' = V, y1'' = 0 while stuck
        f.getEventIndicators(z, NZ)
        mu_s = physics.static_mu(physics.DEFAULT)
        assert z[0] > 1e-9 * 500.0 * mu_s and z[1] > 0.0  # the hysteresis: no event at the restart
        if f.version == 3:  # the <EventIndicator> variables are the indicators
            n = len(inst.model_description.modelVariables)
            assert list(f.getFloat64([n - 2, n - 1])) == list(z)
    finally:
        inst.close()


def test_me_calls_out_of_order_or_with_bad_arrays_are_refused_and_change_nothing(me_fmu):
    inst = me_instance(me_fmu)
    try:
        f = inst.calls
        v = f.version
        z, x = _array(NZ), _array(NX)
        assert f"fmi{v}GetEventIndicators called in instantiated" in refused(inst, f.getEventIndicators, z, NZ)
        assert f"{f.c('derivatives')} called in instantiated" in refused(inst, f.derivatives, x, NX)
        assert f"fmi{v}EnterEventMode called in instantiated" in refused(inst, f.enterEventMode)
        if v == 3:
            assert f.getNumberOfContinuousStates() == NX and f.getNumberOfEventIndicators() == NZ
            assert "no place for the number" in refused(
                inst, f.fmi3GetNumberOfContinuousStates, f.component, None)
        f = _to_continuous_time(inst)
        f.getContinuousStates(x, NX)
        before = list(x)
        bad = _array(NX, before)
        bad[3] = float("nan")
        assert "state 3 must be finite, got nan" in refused(inst, f.setContinuousStates, bad, NX)
        assert "x has 13 values, this model has 14" in refused(inst, f.setContinuousStates, x, 13)
        assert "no x array" in refused(inst, f.setContinuousStates, None, NX)
        assert "derivatives has 15 values" in refused(inst, f.derivatives, _array(15), 15)
        assert "event indicators has 1 values" in refused(inst, f.getEventIndicators, z, 1)
        assert "no event indicators array" in refused(inst, f.getEventIndicators, None, NZ)
        assert f"{f.c('update')} called in continuous-time mode (allowed only in event mode)" \
            in refused(inst, f.update)
        assert f"fmi{v}EnterContinuousTimeMode called in continuous-time mode" \
            in refused(inst, f.enterContinuousTimeMode)
        inst.messages.clear()
        comp = ctypes.c_void_p(f.component)
        if v == 2:
            assert f.dll.fmi2DoStep(comp, ctypes.c_double(0.0), ctypes.c_double(1e-3), 1) == 3
        else:
            assert f.dll.fmi3DoStep(comp, ctypes.c_double(0.0), ctypes.c_double(1e-3), 1, None, None, None,
                                    None) == 3
            assert f.dll.fmi3EnterStepMode(comp) == 3
        assert any(f"fmi{v}DoStep: this instance was instantiated for Model Exchange" in m for m in inst.messages)
        f.getContinuousStates(x, NX)
        assert list(x) == before  # nothing changed
        f.enterEventMode()
        assert f"fmi{v}SetContinuousStates called in event mode (allowed only in continuous-time mode)" \
            in refused(inst, f.setContinuousStates, x, NX)
        assert f"fmi{v}EnterEventMode called in event mode" in refused(inst, f.enterEventMode)
        assert f"fmi{v}SetTime: time must be finite" in refused(inst, f.setTime, float("inf"))
        if v == 3:
            inst.messages.clear()
            assert f.dll.fmi3UpdateDiscreteStates(comp, None, None, None, None, None, None) == 3
            assert any("NULL pointer for one of its six results" in m for m in inst.messages)
        assert not f.update()[0]  # still usable after the refusals
        f.enterContinuousTimeMode()
        f.derivatives(x, NX)
        assert all(np.isfinite(list(x)))
        f.terminate()
        assert f"fmi{v}SetContinuousStates called in terminated" in refused(inst, f.setContinuousStates, x, NX)
    finally:
        inst.close()


def _with_iteration_bound(fmu: Path, out: Path, bound: int) -> Path:
    """A copy of fmu whose binary is its shipped sources/ compiled with DBK_ME_MAX_ITERATIONS bound."""
    import tempfile
    import zipfile

    with zipfile.ZipFile(fmu) as z, tempfile.TemporaryDirectory() as tmp:
        z.extractall(tmp)
        so = next(n for n in z.namelist() if n.startswith("binaries/") and n.endswith(".so"))
        lib = native_build.compile_shared(Path(tmp) / "sources", Path(tmp) / "lib.so",
                                          (f"-DDBK_ME_MAX_ITERATIONS={bound}",), _fmi_version(fmu))
        with zipfile.ZipFile(out, "w") as w:
            for item in z.infolist():
                if item.filename.startswith("binaries/") and item.filename != so:
                    continue  # the linux binary only
                w.writestr(item, lib.read_bytes() if item.filename == so else z.read(item.filename))
    return out


def test_an_event_iteration_that_does_not_settle_is_an_error_not_a_hang(me_fmu, tmp_path):
    """The event iteration is bounded (DBK_ME_MAX_ITERATIONS passes of the stick-slip rules that
    change a mode): built with a bound of 0, the first mode change in event mode is refused with
    the reason, and the instance is then in the error state (only terminate / free / reset)."""
    inst = me_instance(_with_iteration_bound(me_fmu, tmp_path / "bound0.fmu", 0))
    try:
        f = _to_continuous_time(inst)  # at rest: no mode changes on the way
        x = _array(NX)
        f.getContinuousStates(x, NX)
        x[7] = 15.0 * physics.RPM * physics.DEFAULT.R_E * (1.0 + 1e-6)  # lining 1 sticks
        f.setContinuousStates(x, NX)
        f.enterEventMode()
        assert "did not settle in 0 passes of the stick-slip rules" in refused(inst, f.update)
        assert "called in the error state" in refused(inst, f.enterContinuousTimeMode)
    finally:
        inst.close()


def test_me_functions_refuse_a_co_simulation_instance(me_fmu):
    cs = FMUInstance(me_fmu, "cs")
    try:
        f = cs.fmu
        v = _fmi_version(me_fmu)
        if v == 2:
            f.setupExperiment(startTime=0.0)
            f.enterInitializationMode()
        else:
            f.enterInitializationMode(startTime=0.0)
        f.exitInitializationMode()
        z = _array(NZ)
        get = getattr(f.dll, f"fmi{v}GetEventIndicators")
        cs.messages.clear()
        assert get(ctypes.c_void_p(f.component), z, ctypes.c_size_t(NZ)) == 3  # fmi2Error
        assert any("instantiated for Co-Simulation, not Model Exchange" in m for m in cs.messages)
        f.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-3)  # CS goes on
        if v == 3:  # the indicator variables are readable in CS too (the stepper's modes' guards)
            n = len(cs.model_description.modelVariables)
            g = f.getFloat64([n - 2, n - 1])
            assert all(np.isfinite(g)) and min(g) > 0.0  # at rest, 0 rpm start: sliding, no guard crossed
    finally:
        cs.close()


def _without_model_exchange(fmu: Path, out: Path) -> Path:
    """A copy of fmu whose description has no <ModelExchange> (a CS-only build)."""
    import re
    import zipfile

    with zipfile.ZipFile(fmu) as z, zipfile.ZipFile(out, "w") as w:
        for item in z.infolist():
            data = z.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = re.sub(rb"<ModelExchange.*?</ModelExchange>", b"", data, flags=re.S)
            w.writestr(item, data)
    return out


def test_validate_and_history_run_the_model_exchange_interface(native_fmu, tmp_path):
    def cli(*args):
        return subprocess.run([sys.executable, "-m", "harness", *args, "--no-progress"],
                              capture_output=True, text=True, cwd=REPO)

    proc = cli("validate", "--interface", "me", "--fmu", str(native_fmu), "--cases", "paper_150rpm_500N",
               "--output-dir", str(tmp_path / "v"))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "PASSED: 36 checks in 1 cases" in proc.stdout
    cs_only = _without_model_exchange(native_fmu, tmp_path / "cs_only.fmu")
    for verb in (["validate", "--cases", "paper_150rpm_500N"], ["history", "--force", "500", "--rpm", "150"]):
        proc = cli(*verb, "--interface", "me", "--fmu", str(cs_only), "--output-dir", str(tmp_path / verb[0]))
        assert proc.returncode == 2, proc.stdout + proc.stderr
        assert "has no Model Exchange interface (Co-Simulation only)" in proc.stderr
        assert "Traceback" not in proc.stderr
    proc = cli("history", "--interface", "me", "--fmu", str(native_fmu), "--force", "1000", "--rpm", "150",
               "--stop-time", "0.05", "--output-interval", "1e-3", "--output-dir", str(tmp_path / "h"))
    assert proc.returncode == 0, proc.stdout + proc.stderr


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "harness", *args, "--no-progress"],
                          capture_output=True, text=True, cwd=REPO)


def test_validate_and_history_run_fmi3_model_exchange(fmi3_fmu, native_fmu, tmp_path):
    """--interface me with the FMI 3.0 build runs fmpy's FMI 3.0 ME (an FMU3Model under CVode):
    validate passes a case with CS's tolerances, and history writes the FMI 2.0 ME run's numbers
    (the two ME interfaces are one dbk_me.c: equal bit for bit, test_fmi3_me_equals_fmi2_me...)."""
    from fmpy.fmi3 import FMU3Model

    from harness.simulation.fmu import FMURunner

    with FMURunner(fmi3_fmu, interface="me") as runner:
        assert isinstance(runner.fmu, FMU3Model)
    proc = _cli("validate", "--interface", "me", "--fmu", str(fmi3_fmu), "--cases", "paper_150rpm_1000N",
                "--output-dir", str(tmp_path / "v"))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "PASSED: 36 checks in 1 cases" in proc.stdout
    csv = {}
    for version, fmu in ((2, native_fmu), (3, fmi3_fmu)):
        proc = _cli("history", "--interface", "me", "--fmu", str(fmu), "--force", "1000", "--rpm", "150",
                    "--stop-time", "0.2", "--output-interval", "1e-3", "--name", "h",
                    "--output-dir", str(tmp_path / f"h{version}"))
        assert proc.returncode == 0, proc.stdout + proc.stderr
        csv[version] = (tmp_path / f"h{version}" / "h" / "result.csv").read_text()
    assert csv[3] == csv[2] and len(csv[3].splitlines()) > 200


def test_fmi3_model_exchange_follows_an_input_table_as_fmi2_does(fmi3_fmu, native_fmu):
    """FMURunner(interface="me") on the FMI 3.0 build with time-varying inputs (a pressure ramp at
    83 rpm, stick-slip from rest): fmpy applies them to the FMI 3.0 ME instance between the table's
    points (linearly: ME sees the ramp, not a value held over a step), and the rows are the FMI
    2.0 ME run's, bit for bit."""
    from harness.simulation.fmu import FMURunner

    inputs = np.array([(0.0, 1e6, 83 * physics.RPM), (0.05, 3e6, 83 * physics.RPM)],
                      dtype=[("time", float), ("brake_pressure", float), ("disc_speed", float)])
    runs = {}
    for version, fmu in ((2, native_fmu), (3, fmi3_fmu)):
        with FMURunner(fmu, interface="me") as runner:
            # 0.1 ms, as validate's input cases: fmpy's CVode applies the inputs only where it
            # checks the event indicators, so a fast ramp needs short output intervals (limits.md)
            runs[version] = runner.run({}, stop_time=0.05, output_interval=1e-4, input_signals=inputs,
                                       outputs=["brake_pressure", "y1", "v_y1", "a_y1", "brake_torque"])
    for name in runs[3].dtype.names:
        assert np.array_equal(runs[3][name], runs[2][name]), name
    t = runs[3]["time"]
    assert np.allclose(runs[3]["brake_pressure"], np.interp(t, inputs["time"], inputs["brake_pressure"]),
                       rtol=1e-12)
    assert np.ptp(runs[3]["v_y1"]) > 0.0 and np.all(np.isfinite(runs[3]["a_y1"]))


def test_interface_me_refuses_the_pythonfmu_build(fmu_path, tmp_path):
    """The pythonfmu FMU is Co-Simulation only: --interface me is unusable input (exit 2, the
    reason), for validate and for history, never a traceback or a CS run in ME's name."""
    for verb in (["validate", "--cases", "paper_150rpm_500N"], ["history", "--force", "500", "--rpm", "150"]):
        proc = _cli(*verb, "--interface", "me", "--fmu", str(fmu_path), "--output-dir", str(tmp_path / verb[0]))
        assert proc.returncode == 2, proc.stdout + proc.stderr
        assert "has no Model Exchange interface (Co-Simulation only): --interface me needs an FMI 2.0 " \
               "or 3.0 Model Exchange interface" in proc.stderr
        assert "Traceback" not in proc.stderr


def test_an_fmu_state_holds_the_continuous_states_the_modes_and_the_me_phase(me_fmu):
    inst = me_instance(me_fmu)
    try:
        f = _to_continuous_time(inst)
        x, dx0, dx = _array(NX), _array(NX), _array(NX)
        f.getContinuousStates(x, NX)
        f.derivatives(dx0, NX)
        before = list(x)
        saved = f.get_state()
        copy = f.deserialize(f.serialize(saved))
        moved = _array(NX, before)
        moved[7] = 15.0 * physics.RPM * physics.DEFAULT.R_E  # lining 1 at the disc speed: it sticks
        f.setContinuousStates(moved, NX)
        f.enterEventMode()
        while f.update()[0]:
            pass
        assert list(f.get_int([inst.vr["stuck1"]])) == [1]
        for state in (saved, copy):
            f.set_state(state)  # back in continuous-time mode, sliding, at the saved states
            f.getContinuousStates(x, NX)
            f.derivatives(dx, NX)
            assert list(x) == before and list(dx) == list(dx0)
            assert list(f.get_int([inst.vr["stuck1"]])) == [0]
            f.setContinuousStates(x, NX)  # allowed: continuous-time mode
        f.free_state(saved)
        f.free_state(copy)
    finally:
        inst.close()


def test_a_c_model_exchange_host_runs_the_twin_clean_under_valgrind(native_fmu, tmp_path):
    """tests/me_host.c, an ME host of its own (dlopen, fixed-step RK4, events where an indicator
    changes sign over a step, the standard's event iteration), in a bare environment under
    valgrind: the refusals (indicators before initialization, a NaN state, nx 13) are fmi2Error,
    the events are the CS stepper's stick/slip transitions, each settled in two passes, and the
    states those of the stepper (to the RK4 step's event-time error); no memcheck error."""
    import shutil

    from fmpy import extract, read_model_description

    from memcheck import memcheck

    cc = shutil.which("gcc") or shutil.which("cc")
    host = tmp_path / "me_host"
    subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-D_POSIX_C_SOURCE=200809L", "-I",
                    str(native_build.fmi_headers()), str(REPO / "tests" / "me_host.c"), "-o", str(host),
                    "-ldl", "-lm"], check=True, capture_output=True, text=True)
    unzipped = Path(extract(str(native_fmu), unzipdir=str(tmp_path / "fmu")))
    md = read_model_description(str(native_fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    F, Omega, T = 1000.0, 15.0 * physics.RPM, 0.1
    lib = unzipped / "binaries" / "linux64" / f"{md.modelExchange.modelIdentifier}.so"
    args = [str(host), str(lib), md.guid, str(vr["brake_pressure"]), repr(F / physics.DEFAULT.A_piston),
            str(vr["disc_speed"]), repr(Omega), repr(T), "1e-5"]
    out = memcheck(args).stdout.split("\n")
    words = out[0].split()
    assert words[:2] == ["refused", "3"]
    it = stepper.StickSlipIntegrator(physics.DEFAULT, max_step=1e-4)
    it.set_initial([0.0] * 14)
    for _ in range(100):
        it.advance(1e-3, F, Omega)
    events, iterations = int(words[3]), int(words[5])
    assert events == it.n_events and events >= 10  # 12: the linings stick and slip from the start
    assert iterations == 2 * events + 1  # each event (and the initial one) settles in two passes
    x = [float(v) for v in out[1:15]]
    assert np.allclose(x[:7], it.state()[:7], rtol=1e-4, atol=1e-12)  # xc, xd: 0 (symmetric brake)
