"""The native C twin (build_fmu.py --native, harness.building.native_build): one model with
the pythonfmu FMU, in C.

* its modelDescription carries the reference build's variables, with its own GUID, no
  execution tool and its C sources; its library needs only libc and libm;
* its equations (generated from physics.py and stepper.py) agree with physics.py at random
  valid brakes to 1e-12 relative, evaluated through ctypes;
* its stepping agrees with the pythonfmu FMU on every committed reference case and on random
  operating points (seven accelerations to 1e-9 of max|a|), and its stick/slip event times
  with stepper.StickSlipIntegrator's to 1e-9 s;
* bad input is refused with fmi2Error and a logged reason and changes nothing; FMU state
  rollback and serialization repeat a run bit for bit; 40 refuse/reset cycles in the C host
  are clean under valgrind memcheck, in a clean environment.

Skipped, with the reason, where there is no C compiler.
"""
from __future__ import annotations

import ctypes
import math
import os
import random
import shutil
import subprocess
import sys
import time
import zipfile
from dataclasses import fields
from xml.etree import ElementTree as ET

import numpy as np
import pytest

from discbrake7dof import physics, stability, stepper
from refusals import check_refusals, instance as _instance, refused as _refused
from sessions import alive
from harness.paths import FMU_SRC, REFERENCE_DIR, REPO
from harness.building import native_build
from harness.simulation import importers
from harness.simulation.fmu import FMURunner
from harness.validation import reference_set

REASON = native_build.unavailable_reason()
pytestmark = pytest.mark.skipif(REASON is not None, reason=f"native twin not buildable: {REASON}")

ACC = ["a_" + q for q in physics.COORDINATES]
NPAR = len(fields(physics.Parameters))


@pytest.fixture(scope="module")
def native_runner(native_fmu):
    r = FMURunner(native_fmu)
    yield r
    r.close()


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    """The generated equations and the C stepping, exported for ctypes."""
    path = native_build.compile_model_library(tmp_path_factory.mktemp("lib") / "dbk_model.so")
    return ctypes.CDLL(str(path))


def operating_point_start_values(F: float, rpm: float, p: physics.Parameters) -> dict:
    """FMU input start values for clamp force F [N] and disc speed [rpm] of brake p (its piston
    area turns F into the line pressure)."""
    return {"brake_pressure": F / p.A_piston, "disc_speed": rpm * physics.RPM}


def random_brake(rng: random.Random) -> physics.Parameters:
    """A valid brake unlike the paper's: m1 != m2, delta != 1, another Stribeck fit."""
    d = physics.DEFAULT
    scale = lambda v: v * rng.uniform(0.6, 1.6)  # noqa: E731
    p = d.with_values(**{f.name: scale(getattr(d, f.name)) for f in fields(physics.Parameters)
                         if f.name not in ("delta", "mu_c", "delta_mu", "omega_s")})
    return p.with_values(m2=p.m1 * rng.uniform(1.1, 1.8), delta=rng.choice([rng.uniform(0.6, 0.95),
                                                                         rng.uniform(1.05, 2.0)]),
                         mu_c=rng.uniform(0.2, 0.5), delta_mu=rng.uniform(0.02, 0.3),
                         omega_s=rng.uniform(5.0, 60.0)).validated()


def cpar(p: physics.Parameters):
    return (ctypes.c_double * NPAR)(*[getattr(p, f.name) for f in fields(physics.Parameters)])


def call(lib, name, p, *args, n_out):
    out = (ctypes.c_double * n_out)()
    fn = getattr(lib, name)
    fn.restype = None
    fn(cpar(p), *[ctypes.c_double(float(a)) for a in args], out)
    return list(out)


def rel_err(a, b):
    a, b = np.asarray(a, float).ravel(), np.asarray(b, float).ravel()
    d = np.abs(a - b)
    return float(np.max(d / np.where(b != 0.0, np.abs(b), 1.0)))


# --------------------------------------------------------------------------- the build

def test_without_a_compiler_native_build_exits_2_naming_it(tmp_path):
    env = {"PATH": str(tmp_path), "HOME": str(tmp_path)}  # no gcc, no cc
    proc = subprocess.run([sys.executable, str(REPO / "build_fmu.py"), "--native", "--output",
                           str(tmp_path / "x.fmu")], capture_output=True, text=True, env=env, cwd=REPO)
    assert proc.returncode == 2
    assert "no C compiler" in proc.stderr and "gcc" in proc.stderr
    assert not (tmp_path / "x.fmu").exists()


def _variables(xml: bytes) -> list:
    root = ET.fromstring(xml)
    out = []
    for sv in root.find("ModelVariables").findall("ScalarVariable"):
        kind = next(iter(sv))
        out.append((dict(sv.attrib), kind.tag, dict(kind.attrib)))
    return out


def test_model_description_is_the_reference_builds_with_its_own_guid(native_fmu, fmu_path):
    with zipfile.ZipFile(native_fmu) as z, zipfile.ZipFile(fmu_path) as r:
        names = z.namelist()
        nat, ref = z.read("modelDescription.xml"), r.read("modelDescription.xml")
    # names, vrs, causality, units, bounds, starts... (the twin's Model Exchange adds the
    # derivative attributes of its states' rates and ModelStructure/Derivatives)
    cs_only = [(a, k, {n: v for n, v in r.items() if n != "derivative"}) for a, k, r in _variables(nat)]
    assert cs_only == _variables(ref)
    n_root, r_root = ET.fromstring(nat), ET.fromstring(ref)
    assert ET.tostring(n_root.find("UnitDefinitions")) == ET.tostring(r_root.find("UnitDefinitions"))
    n_structure = n_root.find("ModelStructure")
    n_structure.remove(n_structure.find("Derivatives"))
    assert ET.tostring(n_structure) == ET.tostring(r_root.find("ModelStructure"))
    assert n_root.get("guid") != r_root.get("guid")
    cs = n_root.find("CoSimulation")
    assert cs.get("needsExecutionTool") == "false"
    assert [f.get("name") for f in cs.find("SourceFiles")] == ["fmi2_cs.c"]
    assert f"binaries/linux64/{cs.get('modelIdentifier')}.so" in names
    for name in native_build.SOURCE_FILES + native_build.GENERATED:
        assert f"sources/{name}" in names
    assert not any(n.startswith("resources/") for n in names)  # nothing of Python
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(native_fmu)) == []


def test_library_needs_only_libc_and_libm(native_fmu, tmp_path):
    readelf = shutil.which("readelf")
    if readelf is None:
        pytest.skip("no readelf (binutils) to list the library's dependencies")
    with zipfile.ZipFile(native_fmu) as z:
        so = next(n for n in z.namelist() if n.endswith(".so"))
        z.extract(so, tmp_path)
    out = subprocess.run([readelf, "-d", str(tmp_path / so)], capture_output=True, text=True).stdout
    needed = {line.split("[")[1].rstrip("]") for line in out.splitlines() if "(NEEDED)" in line}
    assert needed and needed <= {"libc.so.6", "libm.so.6"}, needed


def test_baked_parameter_set_becomes_the_twins_start_values(tmp_path):
    from harness.parameter_sets import write_ssv

    ssv = write_ssv({"m1": 0.41, "k2": 8.1e5, "max_step": 5e-5}, tmp_path / "mine.ssv")
    out = tmp_path / "mine-native.fmu"
    proc = subprocess.run([sys.executable, str(REPO / "build_fmu.py"), "--native", "--parameters",
                           str(ssv), "--output", str(out)], capture_output=True, text=True, cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    from fmpy import read_model_description

    start = {v.name: v.start for v in read_model_description(str(out)).modelVariables}
    assert float(start["m1"]) == 0.41 and float(start["k2"]) == 8.1e5 and float(start["max_step"]) == 5e-5
    with FMURunner(out) as r:
        res = r.run(operating_point_start_values(800.0, 100.0, physics.DEFAULT), stop_time=0.05,
                    output_interval=1e-3, outputs=["a_y1"])
    integ = stepper.StickSlipIntegrator(physics.DEFAULT.with_values(m1=0.41, k2=8.1e5), 5e-5)
    F, W = 800.0, 100.0 * physics.RPM
    for _ in range(50):
        row = integ.advance_outputs(1e-3, F, W)
    assert abs(res["a_y1"][-1] - row[0]) <= 1e-9 * max(1.0, abs(row[0]))


# --------------------------------------------------------------------------- one model

def test_generated_equations_agree_with_physics_at_random_brakes(lib):
    rng = random.Random(19)
    worst = 0.0
    for _ in range(40):
        p = random_brake(rng)
        F, W = rng.uniform(50.0, 3000.0), rng.choice([-1, 1]) * rng.uniform(0.5, 40.0)
        z = [rng.uniform(-1e-3, 1e-3) for _ in range(7)] + [rng.uniform(-0.5, 0.5) for _ in range(7)]
        checks = [
            (call(lib, "gen_rhs", p, *z, F, W, n_out=14), physics.rhs(z, F, W, p)),
            (call(lib, "gen_jacobian", p, F, W, n_out=196), physics.jacobian(F, W, p)),
            (call(lib, "gen_mass_damping_stiffness", p, F, W, n_out=105),
             [*physics.mass_damping_stiffness(F, W, p)[0],
              *sum(physics.mass_damping_stiffness(F, W, p)[1], []),
              *sum(physics.mass_damping_stiffness(F, W, p)[2], [])]),
            (call(lib, "gen_equilibrium", p, F, W, n_out=14), physics.equilibrium(F, W, p)),
            (call(lib, "gen_negative_damping", p, F, W, n_out=1), [physics.negative_damping(F, W, p)]),
            (call(lib, "gen_stribeck_mu", p, W, n_out=1), [physics.stribeck_mu(W, p)]),
            (call(lib, "gen_friction_force", p, F, W, z[7], n_out=1),
             [physics.friction_force(F, W, z[7], p)]),
            (call(lib, "gen_clamp_force", p, F * 1e4, n_out=1), [physics.clamp_force(F * 1e4, p)]),
            (call(lib, "gen_rk4_step_limit", p, 0.0, n_out=1), [stepper.rk4_step_limit(p)]),
        ]
        for got, want in checks:
            err = rel_err(got, np.asarray(want, float))
            worst = max(worst, err)
            assert err <= 1e-12, (got, want)
    print(f"generated equations vs physics.py: worst relative difference {worst:.3g}")


def _report(lib, p, F, W, modes, y):
    """(y1'', y2'', yc'', Ff1, Ff2) of the C RK4 closures of lining modes `modes` at y."""
    tag = f"{'e' if p.delta == 1.0 else 'p'}{modes[0] + 1}{modes[1] + 1}"
    coef = (ctypes.c_double * 40)()
    f = getattr(lib, f"gen_coef_{tag}")
    f.restype = None
    f(cpar(p), ctypes.c_double(physics.static_mu(p)), ctypes.c_double(F), ctypes.c_double(W), coef)
    out = (ctypes.c_double * 5)()
    g = getattr(lib, f"gen_report_{tag}")
    g.restype = None
    g(coef, (ctypes.c_double * 6)(*y), out)
    return list(out)


def test_the_stepping_equations_are_eq1_term_by_term(lib):
    """The tangential rows the C RK4 evaluates in each pair of lining modes are physics.py's
    eq. 1 with eq. 7 (sliding: the Stribeck force of the mode's sign; stuck: no acceleration,
    the friction force is physics.stick_force)."""
    rng = random.Random(7)
    for _ in range(30):
        p = random_brake(rng) if rng.random() < 0.7 else physics.DEFAULT.with_values(m2=0.4)
        F, W = rng.uniform(50.0, 3000.0), rng.uniform(1.0, 40.0)
        for modes in [(a, b) for a in (-1, 0, 1) for b in (-1, 0, 1)]:
            y = [rng.uniform(-1e-4, 1e-4) for _ in range(3)] + [rng.uniform(-0.3, 0.3) for _ in range(3)]
            for i, s in enumerate(modes):  # a state where each mode holds
                v_rel = W - y[3 + i] / p.R_E
                if s and s * v_rel <= 0:
                    y[3 + i] = (W - s * abs(v_rel) - s * 0.1) * p.R_E
            got = _report(lib, p, F, W, modes, y)
            Ff = []
            for i, s in enumerate(modes):
                if s == 0:
                    Ff.append(physics.stick_force(y[i], y[2], y[3 + i], y[5], 0.0, (p.m1, p.m2)[i], p))
                else:
                    Ff.append(physics.friction_force(F, W, y[3 + i], p))
            want = list(physics.y_accelerations(*y, *Ff, p))
            for i, s in enumerate(modes):
                if s == 0:
                    want[i] = 0.0
            assert rel_err(got[3:], Ff) <= 1e-12
            for g, w in zip(got[:3], want):
                assert abs(g - w) <= 1e-12 * max(abs(w), max(map(abs, Ff)) / p.m1 * 1e-3), (modes, got, want)


def test_x_block_matrix_is_eq1s_normal_rows(lib):
    rng = random.Random(3)
    for _ in range(20):
        p = random_brake(rng)
        A = call(lib, "gen_xblock_matrix", p, n_out=81)
        X = [rng.uniform(-1e-4, 1e-4) for _ in range(4)] + [rng.uniform(-0.1, 0.1) for _ in range(4)]
        F = rng.uniform(0, 3000)
        acc = [sum(A[(4 + r) * 9 + j] * X[j] for j in range(8)) + A[(4 + r) * 9 + 8] * F for r in range(4)]
        want = physics.x_accelerations(*X, F, p)
        scale = max(map(abs, want))
        assert max(abs(a - w) for a, w in zip(acc, want)) <= 1e-12 * scale


class _Model:
    """The C stepping (dbk_model) through ctypes."""

    def __init__(self, lib, p, max_step=1e-4):
        lib.dbk_model_size.restype = ctypes.c_size_t
        self.lib, self.buf = lib, ctypes.create_string_buffer(lib.dbk_model_size())
        lib.dbk_api_init(self.buf, cpar(p), ctypes.c_double(max_step))
        lib.dbk_api_set_initial(self.buf, (ctypes.c_double * 14)())

    def step(self, dt, F, W):
        rc = self.lib.dbk_api_advance(self.buf, ctypes.c_double(dt), ctypes.c_double(F), ctypes.c_double(W))
        assert rc == 0
        row = (ctypes.c_double * 25)()
        self.lib.dbk_api_outputs(self.buf, ctypes.c_double(F), ctypes.c_double(W), row)
        t = (ctypes.c_double * 8)()
        n = self.lib.dbk_api_events(self.buf, t)
        return list(row), list(t[:n])


class _Recording(stepper.StickSlipIntegrator):
    """stepper's integrator, recording the time of each stick/slip event (one substep per
    communication step: the event is at the step start plus the located times so far)."""

    def _substep(self, h, F, Omega):
        self._elapsed, self._located = 0.0, []
        return super()._substep(h, F, Omega)

    def _locate(self, *args):
        got = super()._locate(*args)
        self._located.append(got[0])
        return got

    def _switch(self, y, F, Omega):
        self._elapsed += min(self._located)
        self._located = []
        self.events.append(self.t + self._elapsed)
        return super()._switch(y, F, Omega)


def test_stick_slip_event_times_agree_with_stepper(lib):
    rng = random.Random(11)
    worst, count = 0.0, 0
    for case in range(4):
        p = physics.DEFAULT if case == 0 else random_brake(rng).with_values(delta=1.0) if case == 1 \
            else random_brake(rng)
        F, W = rng.uniform(300.0, 1500.0), rng.uniform(1.0, 25.0)
        py = _Recording(p, 1e-4)
        py.events = []
        c = _Model(lib, p)
        c_events = []
        for k in range(6000):
            py.events_before = len(py.events)
            row_py = py.advance_outputs(1e-4, F, W)
            row_c, ev = c.step(1e-4, F, W)
            c_events += ev
            scale = max(1.0, max(abs(v) for v in row_py[:7]))
            assert max(abs(a - b) for a, b in zip(row_c[:7], row_py[:7])) <= 1e-9 * scale
        assert len(c_events) == len(py.events)
        if c_events:
            worst = max(worst, max(abs(a - b) for a, b in zip(c_events, py.events)))
        count += len(c_events)
    assert count > 20  # stick-slip happened
    assert worst <= 1e-9
    print(f"{count} stick/slip events, times agree to {worst:.3g} s")


# --------------------------------------------------------------------------- against the FMU

def _max_rel(a, b, names):
    return max(float(np.max(np.abs(a[n] - b[n]))) / max(float(np.max(np.abs(b[n]))), 1e-300)
               for n in names)


def test_twin_agrees_with_pythonfmu_on_every_reference_case(native_runner, runner):
    worst = {}
    for name in reference_set.list_cases(REFERENCE_DIR):
        case = reference_set.load_case(REFERENCE_DIR / name)
        rec = case.record
        kw = dict(stop_time=rec["stop_time"], output_interval=rec["step_size"],
                  input_signals=case.inputs, outputs=ACC + ["stuck1", "stuck2"],
                  start_time=rec.get("start_time", 0.0))
        a = native_runner.run(dict(rec["start_values"]), **kw)
        b = runner.run(dict(rec["start_values"]), **kw)
        assert len(a) == len(b)
        peak = max(float(np.max(np.abs(b[n]))) for n in ACC)
        err = max(float(np.max(np.abs(a[n] - b[n]))) for n in ACC) / peak
        worst[name] = err
        assert err <= 1e-9, (name, err)
        assert np.array_equal(a["stuck1"], b["stuck1"]) and np.array_equal(a["stuck2"], b["stuck2"])
    print("accelerations vs pythonfmu, / max|a|: " + ", ".join(f"{k} {v:.2g}" for k, v in worst.items()))


def test_twin_agrees_with_pythonfmu_at_random_operating_points(native_runner, runner):
    rng = random.Random(5)
    for _ in range(4):
        sv = operating_point_start_values(rng.uniform(100.0, 2500.0), rng.uniform(-200.0, 300.0),
                                          physics.DEFAULT)
        sv.update({"m2": rng.uniform(0.3, 0.5), "delta": rng.uniform(0.7, 1.5)})
        outs = ACC + ["growth_rate", "unstable_frequency", "n_unstable", "Ff1", "mu2"]
        a = native_runner.run(sv, stop_time=0.4, output_interval=1e-4, outputs=outs)
        b = runner.run(sv, stop_time=0.4, output_interval=1e-4, outputs=outs)
        peak = max(float(np.max(np.abs(b[n]))) for n in ACC)
        assert max(float(np.max(np.abs(a[n] - b[n]))) for n in ACC) <= 1e-9 * peak
        assert np.array_equal(a["n_unstable"], b["n_unstable"])
        assert np.allclose(a["growth_rate"], b["growth_rate"], rtol=1e-8, atol=1e-8)
        assert np.allclose(a["unstable_frequency"], b["unstable_frequency"], rtol=1e-9, atol=1e-9)


def test_live_stability_agrees_with_stability_py(lib):
    rng = random.Random(23)
    lib.dbk_api_live.restype = ctypes.c_int
    for k in range(60):
        p = random_brake(rng) if k % 2 else physics.DEFAULT
        F = 0.0 if k % 7 == 0 else rng.uniform(10.0, 3000.0)
        W = 0.0 if k % 5 == 0 else rng.uniform(-40.0, 40.0)
        n, g, f = ctypes.c_int(), ctypes.c_double(), ctypes.c_double()
        assert lib.dbk_api_live(cpar(p), ctypes.c_double(F), ctypes.c_double(W), ctypes.byref(n),
                                ctypes.byref(g), ctypes.byref(f)) == 0
        want = stability.live_outputs(F, W, p)
        assert n.value == want[0], (F, W, p)
        assert abs(g.value - want[1]) <= 1e-7 * max(1.0, abs(want[1]))
        assert abs(f.value - want[2]) <= 1e-9 * max(1.0, want[2])
    # just past the stability boundary, a growth rate of 5e-10 1/s: within ZERO_TOL, not unstable
    # (issue 24 s.5: a twin counting every positive real part passed every test)
    from scipy.optimize import brentq

    W = 10.0
    F = brentq(lambda F: stability.live_outputs(F, W, physics.DEFAULT)[1] - 5e-10, 600.0, 700.0,
               xtol=1e-13, rtol=1e-15)
    n, g, f = ctypes.c_int(), ctypes.c_double(), ctypes.c_double()
    assert lib.dbk_api_live(cpar(physics.DEFAULT), ctypes.c_double(F), ctypes.c_double(W), ctypes.byref(n),
                            ctypes.byref(g), ctypes.byref(f)) == 0
    assert 0.0 < g.value < stability.ZERO_TOL
    assert (n.value, f.value) == (0, 0.0) == stability.live_outputs(F, W, physics.DEFAULT)[::2]


def test_discbrake_validate_passes_the_twin(native_fmu, tmp_path):
    proc = subprocess.run([sys.executable, "-m", "harness", "validate", "--fmu", str(native_fmu),
                           "--output-dir", str(tmp_path)], capture_output=True, text=True, cwd=REPO)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "PASSED" in proc.stdout


# --------------------------------------------------------------------------- refusals, state

BAD_SETS = [("brake_pressure", math.nan, "input brake_pressure must be finite, got nan"),
            ("disc_speed", math.inf, "input disc_speed must be finite, got inf"),
            ("m1", -math.inf, "parameter m1 must be finite, got -inf"),
            ("delta", math.nan, "parameter delta must be finite, got nan")]
BAD_PARAMETERS = [("m1", -1.0, "invalid parameter: parameter m1 must be > 0, got -1.0"),
                  ("k2", -5.0, "invalid parameter: parameter k2 must be >= 0, got -5.0"),
                  ("max_step", 1e-9, "max_step = 1e-09 s is below 1e-07 s"),
                  ("max_step", 1e-2, "is beyond the RK4 stability limit"),
                  # at the edges of the rules: a > 0 parameter at 0, max_step just past the limit
                  ("A_piston", 0.0, "invalid parameter: parameter A_piston must be > 0, got 0.0"),
                  ("max_step", 1.05 * stepper.rk4_step_limit(physics.DEFAULT),
                   "is beyond the RK4 stability limit")]
BAD_STEPS = [0.0, -1e-4, math.inf, math.nan]


@pytest.mark.parametrize("build", ["native", "pythonfmu"])
def test_bad_input_is_refused_as_the_pythonfmu_fmu_refuses_it(build, native_fmu, fmu_path):
    """The same reasons from both builds; the twin's refusal changes nothing (a run with the
    refused calls repeats one without them bit for bit)."""
    path = native_fmu if build == "native" else fmu_path
    check_refusals(path, BAD_SETS, BAD_PARAMETERS, BAD_STEPS)


def _run(f, vr, steps, refuse=None, t0=0.0):
    out = []
    for k in range(steps):
        if refuse is not None and k % 7 == 3:
            refuse(k)
        f.doStep(t0 + k * 1e-4, 1e-4)
        out.append(f.getReal([vr[n] for n in ACC + ["y1", "v_y1"]]) + f.getInteger([vr["stuck1"]]))
    return out


def _started(inst, F=1000.0, rpm=150.0):
    f, vr = inst.fmu, inst.vr
    f.setupExperiment(startTime=0.0)
    sv = operating_point_start_values(F, rpm, physics.DEFAULT)
    f.setReal([vr[k] for k in sv], list(sv.values()))
    f.enterInitializationMode()
    f.exitInitializationMode()
    return f, vr


def test_twins_refusals_change_nothing(native_fmu):
    clean = _instance(native_fmu)
    want = _run(*_started(clean), 400)
    clean.close()
    inst = _instance(native_fmu)
    f, vr = inst.fmu, inst.vr
    f.setupExperiment(startTime=0.0)
    f.setReal([vr["m1"]], [-1.0])
    f.enterInitializationMode()
    assert "m1 must be > 0" in _refused(inst, f.exitInitializationMode)
    f.setReal([vr["m1"]], [physics.DEFAULT.m1])  # still in initialization mode: fix it and go on
    sv = operating_point_start_values(1000.0, 150.0, physics.DEFAULT)
    f.setReal([vr[k] for k in sv], list(sv.values()))
    f.exitInitializationMode()

    def refuse(k):
        assert "must be finite" in _refused(inst, f.setReal, [vr["brake_pressure"], vr["disc_speed"]],
                                            [sv["brake_pressure"] * 2, math.nan])
        assert "step size" in _refused(inst, f.doStep, k * 1e-4, -1.0)
        assert "fixed parameter" in _refused(inst, f.setReal, [vr["k2"]], [1e5])
        assert "not of type Real" in _refused(inst, f.getReal, [vr["stuck1"]])
        assert "called in step mode" in _refused(inst, f.enterInitializationMode)
        n_vars = len(vr)  # one past the last value reference
        assert f"no variable with valueReference={n_vars}" in _refused(inst, f.getReal, [n_vars])
    assert _run(f, vr, 400, refuse) == want
    f.terminate()
    assert "called in terminated" in _refused(inst, f.doStep, 0.04, 1e-4)
    assert "cannot be set after fmi2Terminate" in _refused(inst, f.setReal, [vr["brake_pressure"]], [1.0])
    inst.close(terminate=False)


def test_twin_rollback_and_serialized_state_repeat_a_run_bit_for_bit(native_fmu):
    inst = _instance(native_fmu)
    f, vr = _started(inst, F=500.0, rpm=15.0)  # stick-slip: modes and events in the state
    _run(f, vr, 10)  # saved while a lining sticks
    state = f.getFMUstate()
    blob = f.serializeFMUstate(state)
    first = _run(f, vr, 1500, t0=1e-3)  # the communication points go on from the state's time
    f.setFMUstate(state)
    assert _run(f, vr, 1500, t0=1e-3) == first
    f.freeFMUstate(state)
    other = _instance(native_fmu)
    g, _ = _started(other)
    restored = g.deSerializeFMUstate(blob)
    g.setFMUstate(restored)
    g.freeFMUstate(restored)
    assert _run(g, other.vr, 1500, t0=1e-3) == first
    assert any(row[-1] == 1 for row in first)  # a lining stuck in the repeated part
    bad = bytearray(blob)
    bad[3] ^= 0xFF  # another build's (another GUID's) state is refused
    assert "not a state of this FMU" in _refused(other, g.deSerializeFMUstate, bytes(bad))
    other.close()
    inst.close()


def test_forty_refuse_reset_cycles_are_clean_under_valgrind(native_fmu, tmp_path):
    from memcheck import memcheck

    host = importers.compile_c_host(tmp_path / "host")
    # refused at fmi2SetReal and at fmi2ExitInitializationMode; refused at fmi2SetReal, then
    # 100 steps (stuck linings: F > 0 at zero disc speed) with the live eigenvalues read
    for k, (start, refusals) in enumerate(((
            {"brake_pressure": math.nan, "disc_speed": 15.0, "m1": -1.0}, 80),
            ({"brake_pressure": 2.8e6, "disc_speed": math.inf}, 40))):
        args = importers.c_host_command(native_fmu, start, 0.01, 1e-4,
                                        outputs=ACC + ["growth_rate", "brake_torque"], host=host,
                                        workdir=tmp_path / str(k), options=["--cycles", "40"])
        assert memcheck(args).stdout.split() == ["cycles", "40", "refused", str(refusals)]


def test_c_host_runs_the_twin_in_a_clean_environment(native_fmu, runner, tmp_path):
    sv = operating_point_start_values(1000.0, 150.0, physics.DEFAULT)
    c = importers.run_c_host(native_fmu, sv, 0.3, 1e-4, outputs=ACC, workdir=tmp_path, env={})
    ref = runner.run(sv, stop_time=0.3, output_interval=1e-4, outputs=ACC)
    peak = max(float(np.max(np.abs(ref[n]))) for n in ACC)
    assert max(float(np.max(np.abs(c[n] - ref[n]))) for n in ACC) <= 1e-9 * peak


# --------------------------------------------------------------------------- the harness runs it

def test_harness_verbs_run_the_twin_as_they_run_the_pythonfmu_fmu(native_fmu, fmu_path, tmp_path):
    """`run` prints the same summary with either build; `stop` and `vehicle` (the twin as the
    brake in the closed loop) run it."""
    lines = {}
    for build, path in (("native", native_fmu), ("pythonfmu", fmu_path)):
        proc = subprocess.run([sys.executable, "-m", "harness", "run", "--no-progress", "--fmu", str(path)],
                              capture_output=True, text=True, cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr[-2000:]
        lines[build] = proc.stdout.strip().splitlines()
    for build in lines:  # the first line names the brake (the paper's) and the build
        assert lines[build][0].startswith("brake: the paper's"), lines[build][0]
    assert len(lines["native"]) == 4 and lines["native"][1:] == lines["pythonfmu"][1:]
    for verb in (["stop"], ["vehicle", "--stop-time", "0.5"]):
        proc = subprocess.run([sys.executable, "-m", "harness", *verb, "--no-progress", "--fmu",
                               str(native_fmu), "--output-dir", str(tmp_path / verb[0])],
                              capture_output=True, text=True, cwd=tmp_path)
        assert proc.returncode == 0, verb[0] + ": " + (proc.stdout + proc.stderr)[-3000:]
    assert not (tmp_path / "artifacts" / "DiscBrake7DOF.fmu").exists()  # nothing built instead


@pytest.mark.parametrize("build", ["fmi2", "fmi3"])
def test_source_fmu_compiled_by_fmpys_build_support_gives_the_same_results(build, request, native_runner,
                                                                           tmp_path):
    """sources/ and <SourceFiles> (FMI 3.0: buildDescription.xml) are enough:
    fmpy.build.build_platform_binary (CMake with fmpy's own FMI headers) compiles them into a
    binary that runs the same brake."""
    if shutil.which("cmake") is None:
        pytest.skip("no cmake: fmpy's build support needs it")
    native_fmu = request.getfixturevalue("native_fmu" if build == "fmi2" else "fmi3_fmu")

    unzip = tmp_path / "fmu"
    with zipfile.ZipFile(native_fmu) as z:
        z.extractall(unzip)
    shutil.rmtree(unzip / "binaries")
    (tmp_path / "build").mkdir()
    proc = subprocess.run([sys.executable, "-c", "import sys; from fmpy.build import build_platform_binary;"
                           " build_platform_binary(sys.argv[1], build_dir=sys.argv[2])", str(unzip),
                           str(tmp_path / "build")], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    rebuilt = tmp_path / "rebuilt.fmu"
    with zipfile.ZipFile(rebuilt, "w") as z:
        for f in sorted(unzip.rglob("*")):
            if f.is_file():
                z.write(f, f.relative_to(unzip).as_posix())
    sv = operating_point_start_values(500.0, 15.0, physics.DEFAULT)
    with FMURunner(rebuilt) as r:
        a = r.run(sv, stop_time=0.5, output_interval=1e-4, outputs=ACC + ["stuck1"])
    b = native_runner.run(sv, stop_time=0.5, output_interval=1e-4, outputs=ACC + ["stuck1"])
    peak = max(float(np.max(np.abs(b[n]))) for n in ACC)
    assert max(float(np.max(np.abs(a[n] - b[n]))) for n in ACC) <= 1e-9 * peak
    assert np.array_equal(a["stuck1"], b["stuck1"])


def test_vehicle_brake_native_builds_the_default_twin_once_and_runs_it(tmp_path):
    env = dict(os.environ, DISCBRAKE_ARTIFACTS=str(tmp_path / "artifacts"))
    cmd = [sys.executable, "-m", "harness", "vehicle", "--brake", "native", "--stop-time", "0.3",
           "--no-progress", "--output-dir", str(tmp_path)]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, env=env)
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-3000:]
    twin = tmp_path / "artifacts" / "DiscBrake7DOF-native.fmu"
    assert f"brake: the native twin {twin}" in proc.stdout
    assert native_build.is_native(twin) and native_build.stale(twin) is None
    assert not (tmp_path / "artifacts" / "DiscBrake7DOF.fmu").exists()  # the pythonfmu build not needed
    built = twin.stat().st_mtime_ns
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, env=env)
    assert proc.returncode == 0 and "rebuilding" not in proc.stderr
    assert twin.stat().st_mtime_ns == built  # up to date: used as it is
    bad = [sys.executable, "-m", "harness", "vehicle", "--brake", "native", "--fmu", str(twin)]
    proc = subprocess.run(bad, capture_output=True, text=True, cwd=tmp_path, env=env)
    assert proc.returncode == 2 and "--brake native with --fmu" in proc.stderr


def test_a_stale_default_twin_is_named_and_rebuilt(native_fmu, tmp_path):
    old = tmp_path / "DiscBrake7DOF-native.fmu"
    with zipfile.ZipFile(native_fmu) as zin, zipfile.ZipFile(old, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "sources/dbk_model_gen.c":
                data = data.replace(b"exp(", b"expm1(", 1)  # as if generated from another model
            zout.writestr(item.filename, data)
    assert native_build.stale(native_fmu) is None
    assert "physics.py, stepper.py" in native_build.stale(old)
    native_build.ensure_native(old)
    assert native_build.stale(old) is None


# --------------------------------------------------------------------------- the FMI 3.0 build

def test_fmi3_build_has_the_same_variables_and_validates(fmi3_fmu, native_fmu):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmi3_fmu)) == []
    m3, m2 = read_model_description(str(fmi3_fmu)), read_model_description(str(native_fmu))
    assert m3.fmiVersion == "3.0" and m3.coSimulation.needsExecutionTool is not True
    types = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}
    v3 = {v.name: v for v in m3.modelVariables}
    assert v3.pop("time").causality == "independent"
    for i in (1, 2):  # the Model Exchange's event indicators (tests/test_native_me.py)
        assert v3.pop(f"event_indicator_{i}").causality == "local"
    assert list(v3) == [v.name for v in m2.modelVariables]
    for v in m2.modelVariables:
        w = v3[v.name]
        assert (w.valueReference, w.causality, w.variability, w.type, w.start, w.unit,
                w.displayUnit, w.min, w.description) == (
            v.valueReference, v.causality, v.variability, types[v.type], v.start, v.unit,
            v.displayUnit, v.min, v.description), v.name
    with zipfile.ZipFile(fmi3_fmu) as z:
        names = z.namelist()
        layer = z.read("sources/nat_fmi3.c")  # the FMI 3.0 API every native model shares
    assert "sources/buildDescription.xml" in names and "sources/fmi3_cs.c" in names
    assert layer == (FMU_SRC / "native" / "nat_fmi3.c").read_bytes()
    assert "binaries/x86_64-linux/DiscBrake7DOF.so" in names


def test_fmi3_build_runs_the_fmi2_twin_bit_for_bit_and_passes_validate(fmi3_fmu, native_runner, tmp_path):
    sv = operating_point_start_values(500.0, 15.0, physics.DEFAULT)
    outs = ACC + ["stuck1", "growth_rate", "n_unstable", "brake_torque"]
    with FMURunner(fmi3_fmu) as r:
        a = r.run(sv, stop_time=1.0, output_interval=1e-4, outputs=outs)
        with pytest.raises(Exception) as info:
            r.run(dict(sv, brake_pressure=math.nan), stop_time=0.01, output_interval=1e-4, outputs=ACC)
        assert "input brake_pressure must be finite, got nan" in str(info.value)
    b = native_runner.run(sv, stop_time=1.0, output_interval=1e-4, outputs=outs)
    for n in outs:
        assert np.array_equal(a[n], b[n]), n
    proc = subprocess.run([sys.executable, "-m", "harness", "validate", "--fmu", str(fmi3_fmu),
                           "--output-dir", str(tmp_path)], capture_output=True, text=True, cwd=REPO)
    assert proc.returncode == 0 and "PASSED" in proc.stdout, proc.stdout[-2000:] + proc.stderr[-2000:]
    proc = subprocess.run([sys.executable, "-m", "harness", "vehicle", "--fmu", str(fmi3_fmu),
                           "--output-dir", str(tmp_path)], capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 2 and "the closed loop" in proc.stderr and "FMI 2.0" in proc.stderr


def test_fmi3_rollback_and_serialized_state_repeat_a_run_bit_for_bit(fmi3_fmu):
    from harness.simulation.fmu import FMUInstance

    def run(f, vr, steps, t0):
        rows = []
        for k in range(steps):
            f.doStep(t0 + k * 1e-4, 1e-4)
            rows.append(f.getFloat64([vr[n] for n in ACC]) + f.getInt32([vr["stuck1"]]))
        return rows

    inst = FMUInstance(fmi3_fmu, "fmi3_state")
    vr = {v.name: v.valueReference for v in inst.model_description.modelVariables}
    f = inst.fmu
    sv = operating_point_start_values(500.0, 15.0, physics.DEFAULT)
    f.enterInitializationMode()
    f.setFloat64([vr[k] for k in sv], list(sv.values()))
    f.exitInitializationMode()
    run(f, vr, 10, 0.0)
    state = f.getFMUState()
    blob = f.serializeFMUState(state)
    first = run(f, vr, 1500, 1e-3)
    f.setFMUState(state)
    assert run(f, vr, 1500, 1e-3) == first
    f.setFMUState(f.deserializeFMUState(blob))
    assert run(f, vr, 1500, 1e-3) == first
    assert any(row[-1] == 1 for row in first)
    assert f.getFloat64([vr["time"]])[0] == pytest.approx(1e-3 + 1500e-4, abs=1e-12)
    inst.close()


def test_cross_check_layout_of_both_builds_passes_fmpys_validation(native_fmu, fmu_path, tmp_path):
    out = tmp_path / "xc"
    proc = subprocess.run([sys.executable, "-m", "harness", "cross-check", "--no-progress", "--fmu",
                           str(fmu_path), "--native-fmu", str(native_fmu), "--case", "ramp_83rpm_1to3MPa",
                           "--output-dir", str(out)], capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-3000:]
    assert "2 FMU folder(s), no problems" in proc.stdout
    root = out / "fmus" / "2.0" / "cs" / "linux64"
    folders = {tool: root / tool / "0.1.0" / "DiscBrake7DOF" for tool in ("discbrake", "discbrake-native")}
    for folder in folders.values():
        for name in ("DiscBrake7DOF.fmu", "DiscBrake7DOF_ref.csv", "DiscBrake7DOF_in.csv",
                     "DiscBrake7DOF_ref.opt", "ReadMe.md"):
            assert (folder / name).is_file(), folder / name
    ref = {t: (f / "DiscBrake7DOF_ref.csv").read_text() for t, f in folders.items()}
    assert ref["discbrake"] == ref["discbrake-native"]  # the same results, to the last digit written
    # the check can fail: a column that is no variable of the FMU is a problem
    from fmpy.cross_check.validate_vendor_repo import validate_repo

    bad = folders["discbrake-native"] / "DiscBrake7DOF_ref.csv"
    bad.write_text(ref["discbrake-native"].replace('"a_y1"', '"a_q1"', 1))
    assert validate_repo(str(out))[2]


def test_live_stability_rules_are_read_from_stability_py(tmp_path):
    """ZERO_TOL and what unstable_frequency is when nothing is unstable come from stability.py:
    a copy of the sources with the other rule gives a twin that follows it."""
    from harness.paths import FMU_SRC

    src = tmp_path / "fmu_src"
    shutil.copytree(FMU_SRC, src, ignore=shutil.ignore_patterns("__pycache__"))
    path = src / "discbrake7dof" / "stability.py"
    text = path.read_text()
    always = "return n, top.real, abs(top.imag) / _TWO_PI\n"
    only = "return n, top.real, abs(top.imag) / _TWO_PI if n > 0 else 0.0\n"
    assert (always in text) != (only in text)
    path.write_text(text.replace(always, only) if always in text else text.replace(only, always))
    from harness.building.description import load_sources as _load
    import importlib

    patched = importlib.import_module(_load(src / "discbrake7dof").__name__ + ".stability")
    rules = {True: native_build.stability_rules(), False: native_build.stability_rules(src)}
    assert rules[True] != rules[False]
    lib2 = ctypes.CDLL(str(native_build.compile_model_library(tmp_path / "lib.so", src)))
    lib2.dbk_api_live.restype = ctypes.c_int
    p = physics.DEFAULT
    for F, W in ((500.0, 150.0 * physics.RPM), (1000.0, 150.0 * physics.RPM)):  # stable, unstable
        n, g, f = ctypes.c_int(), ctypes.c_double(), ctypes.c_double()
        assert lib2.dbk_api_live(cpar(p), ctypes.c_double(F), ctypes.c_double(W), ctypes.byref(n),
                                 ctypes.byref(g), ctypes.byref(f)) == 0
        want = patched.live_outputs(F, W, p)
        assert n.value == want[0] and abs(f.value - want[2]) <= 1e-9 * max(1.0, want[2])
    assert patched.live_outputs(500.0, 150.0 * physics.RPM, p)[0] == 0  # the first point is stable


def test_the_report_shows_both_builds_side_by_side(native_fmu, fmu_path, tmp_path):
    """discbrake report's 'The two builds': each build's validation verdict from its own
    validation.json and its run time, the failing one marked."""
    import json

    from harness.commands.report import builds_lines

    for folder, passed in (("validation", True), ("validation-native", False)):
        (tmp_path / folder).mkdir()
        checks = [{"metric": "nrmse", "error": 1e-4, "passed": True},
                  {"metric": "rms_final", "error": 1e-3, "passed": passed}]
        (tmp_path / folder / "validation.json").write_text(json.dumps({"passed": passed,
                                                                       "checks": checks}))
    text = "\n".join(builds_lines(fmu_path, native_fmu, None, tmp_path))
    ref_row, twin_row = [line for line in text.splitlines() if line.startswith("| ") and "FMU" not in line.split("|")[1]][-2:]
    assert "PASSED" in ref_row and "2 of 2" in ref_row
    assert "**FAILED**" in twin_row and "1 of 2" in twin_row
    assert float(twin_row.rstrip(" |").rsplit("|", 1)[1]) > 0
    assert "was not built: no C compiler" in "\n".join(builds_lines(fmu_path, None, "no C compiler", tmp_path))


def test_the_report_takes_a_builds_timing_it_measured_before(native_fmu, fmu_path, tmp_path,
                                                              monkeypatch):
    """make_report times the pythonfmu FMU while the twin's first compile runs and the twin
    alone at the end: builds_lines measures only a build whose timing it was not given."""
    from harness.commands import report

    timed = []
    monkeypatch.setattr(report, "_run_seconds", lambda path: timed.append(path) or 0.25)
    text = "\n".join(report.builds_lines(fmu_path, native_fmu, None, tmp_path, {fmu_path: 1.5}))
    assert timed == [native_fmu]
    rows = [line for line in text.splitlines() if line.startswith("| pythonfmu") or
            line.startswith("| native")]
    assert rows[0].rstrip(" |").endswith("1.500") and rows[1].rstrip(" |").endswith("0.250")


def _group_of(pid: int):
    try:
        return os.getpgid(pid)
    except OSError:
        return None


def _needs_a_compiler():
    reason = native_build.unavailable_reason()
    if reason:
        pytest.skip(f"native twin not buildable: {reason}")


def test_a_native_build_under_way_ends_its_compiles_and_leaves_nothing_when_closed(tmp_path):
    """start_native: the compiles run in processes of their own (one_at_a_time: the win64 one
    only once result() is called); close() before result() ends them and leaves no FMU, no
    .part file and no temporary folder."""
    _needs_a_compiler()
    out = tmp_path / "X-native.fmu"
    build = native_build.start_native(out, one_at_a_time=True)
    first, *rest = build.compiles
    assert first.proc is not None and first.proc.poll() is None   # compiling now
    assert all(c.proc is None for c in rest)                        # not started yet
    tmp = build.tmp
    time.sleep(0.3)                                                 # the driver starts cc1
    group = [pid for pid in map(int, filter(str.isdigit, os.listdir("/proc")))
             if _group_of(pid) == first.proc.pid]
    assert len(group) >= 2                                          # gcc and its cc1
    build.close()
    assert first.proc.poll() is not None
    deadline = time.monotonic() + 1.0                               # SIGKILL takes a moment
    while [pid for pid in group if alive(pid)] and time.monotonic() < deadline:
        time.sleep(0.02)
    assert not [pid for pid in group if alive(pid)]              # cc1 ended with its driver
    assert not tmp.exists() and not out.exists() and not out.with_name(out.name + ".part").exists()


def test_a_failed_compile_is_an_error_with_the_compilers_words_and_writes_no_fmu(tmp_path,
                                                                                 monkeypatch):
    _needs_a_compiler()
    missing = tmp_path / "no_such_header.h"
    monkeypatch.setattr(native_build, "CFLAGS", native_build.CFLAGS + ("-include", str(missing)))
    out = tmp_path / "X-native.fmu"
    with pytest.raises(RuntimeError, match="compiling the native twin failed") as info:
        native_build.build_native(out, windows=False)
    assert "no_such_header.h" in str(info.value)
    assert not out.exists() and not out.with_name(out.name + ".part").exists()


# --------------------------------------------------------------------------- every output, asymmetric

#: an asymmetric brake (m1 != m2, delta != 1): a symmetric one hides a lining's value reported for
#: the other, xc and xd swapped (both zero there), one lining's friction used for both (issue 24 s.5)
ASYMMETRIC = {"m1": 0.30, "m2": 0.42, "mc": 5.0, "delta": 1.4, "c1": 7.0, "k1": 1.7e5}


def _every_output(inst):
    md = inst.model_description
    reals = [v.name for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    ints = [v.name for v in md.modelVariables if v.causality == "output" and v.type == "Integer"]
    return reals, ints


def _outputs(f, vr, rows):
    reals, ints = rows["names"]
    return f.getReal([vr[n] for n in reals]) + [float(x) for x in f.getInteger([vr[n] for n in ints])]


#: the input changes of _schedule: step -> (input, factor of its start value)
_CHANGES = {150: ("brake_pressure", 1.6), 260: ("disc_speed", 0.25), 380: ("brake_pressure", 0.7),
            450: ("brake_pressure", 0.0)}


def _schedule(f, vr, sv, k0, k1, rows):
    """Steps k0..k1-1 of 1e-4 s with the inputs changed between steps (pressure up at 150, the
    disc slowed at 260, pressure down at 380, the brake released at 450); every output recorded
    after each step, and at each change also read before the next step (the outputs at the new
    inputs and the state of the step before)."""
    for k in range(k0, k1):
        if k in _CHANGES:
            name, factor = _CHANGES[k]
            f.setReal([vr[name]], [factor * sv[name]])
            rows.setdefault(("before", k), []).append(_outputs(f, vr, rows))
        f.doStep(k * 1e-4, 1e-4)
        rows.setdefault(k, []).append(_outputs(f, vr, rows))


def _asymmetric_run(path):
    inst = _instance(path)
    f, vr = inst.fmu, inst.vr
    p = physics.DEFAULT.with_values(**ASYMMETRIC)
    sv = {**{fl.name: float(getattr(p, fl.name)) for fl in fields(p)},
          **operating_point_start_values(1000.0, 150.0, p)}
    f.setupExperiment(startTime=0.0)
    f.setReal([vr[k] for k in sv], list(sv.values()))
    f.setBoolean([vr["start_at_equilibrium"]], [True])  # sliding at once: the linings part
    f.enterInitializationMode()
    f.exitInitializationMode()
    rows = {"names": _every_output(inst)}
    _schedule(f, vr, sv, 0, 300, rows)
    state = f.getFMUstate()            # restored after the inputs changed twice
    _schedule(f, vr, sv, 300, 500, rows)
    f.setFMUstate(state)
    rows["restored"] = _outputs(f, vr, rows)  # the state's outputs, before any input is set
    f.setReal([vr["brake_pressure"], vr["disc_speed"]],
              [1.6 * sv["brake_pressure"], 0.25 * sv["disc_speed"]])  # the inputs at step 300
    _schedule(f, vr, sv, 300, 500, rows)
    f.freeFMUstate(state)
    inst.close()
    return rows


def test_every_output_of_the_twin_is_the_pythonfmu_fmus_on_an_asymmetric_brake(native_fmu, fmu_path):
    """Every output (not only the accelerations) of both builds on an asymmetric brake, with the
    inputs changed between steps (read before the next step too) and an FMU state restored: the
    twin equals the pythonfmu FMU to 1e-9 of each output's scale, a restored state gives the
    outputs it was saved with and repeats its own run bit for bit."""
    a, b = _asymmetric_run(native_fmu), _asymmetric_run(fmu_path)
    names = a["names"][0] + a["names"][1]
    assert b["names"] == a["names"] and {"xc", "xd", "mu1", "mu2", "Ff1", "Ff2", "brake_torque",
                                         "growth_rate", "n_unstable", "stuck1", "stuck2"} <= set(names)
    for k in range(300, 500):
        assert a[k][0] == a[k][1] and b[k][0] == b[k][1], k  # the restored state: bit for bit
    assert a["restored"] == a[299][0] and b["restored"] == b[299][0]  # the whole instance restored
    # after each input change, and before the next step, too (the outputs at the new inputs)
    keys = list(range(500)) + [("before", k) for k in sorted(_CHANGES)]
    assert [a[k][-1] for k in keys if isinstance(k, tuple) and k[1] >= 300] == \
        [a[k][0] for k in keys if isinstance(k, tuple) and k[1] >= 300]
    A = np.array([a[k][0] for k in keys])
    B = np.array([b[k][0] for k in keys])
    scale = np.maximum(np.max(np.abs(B), axis=0), 1e-300)
    err = np.max(np.abs(A - B), axis=0) / scale
    worst = {n: float(e) for n, e in zip(names, err) if e > 1e-9}
    assert worst == {}, worst
    col = {n: i for i, n in enumerate(names)}
    # the brake is asymmetric in every output that could hide a slip
    assert np.max(np.abs(B[:, col["mu1"]] - B[:, col["mu2"]])) > 1e-6
    assert np.max(np.abs(B[450:500, col["mu1"]] - B[450:500, col["mu2"]])) > 1e-6  # released: F = 0
    assert np.max(np.abs(B[:, col["Ff1"]] - B[:, col["Ff2"]])) > 1e-3
    assert np.max(np.abs(B[:, col["xc"]] - B[:, col["xd"]])) > 1e-9
    assert len(np.unique(B[:, col["growth_rate"]])) > 2  # the live eigenvalues follow the inputs


def _stuck_then_faster(path):
    """Every output after each of 10 steps at 500 N, 15 rpm (a lining sticks), then read again
    after the disc speed went up to 40 rpm, before the next step."""
    inst = _instance(path)
    f, vr = _started(inst, F=500.0, rpm=15.0)
    rows = {"names": _every_output(inst)}
    out = []
    for k in range(10):
        f.doStep(k * 1e-4, 1e-4)
        out.append(_outputs(f, vr, rows))
    f.setReal([vr["disc_speed"]], [40.0 * physics.RPM])
    out.append(_outputs(f, vr, rows))
    inst.close()
    return rows["names"][0] + rows["names"][1], np.array(out)


def test_a_stuck_lining_read_after_the_disc_sped_up_slides_in_both_builds(native_fmu, fmu_path):
    """A read after an input change takes the lining modes to the new inputs (refresh_modes): a
    lining stuck at 15 rpm slides once the disc turns at 40 rpm, before any step, in the twin as
    in the pythonfmu FMU (issue 24 s.5: a twin reading the old modes passed every test)."""
    names, a = _stuck_then_faster(native_fmu)
    _, b = _stuck_then_faster(fmu_path)
    col = {n: i for i, n in enumerate(names)}
    assert b[9, col["stuck1"]] == 1.0 and b[10, col["stuck1"]] == 0.0 == a[10, col["stuck1"]]
    scale = np.maximum(np.max(np.abs(b), axis=0), 1e-300)
    worst = {n: float(e) for n, e in zip(names, np.max(np.abs(a - b), axis=0) / scale) if e > 1e-9}
    assert worst == {}, worst
