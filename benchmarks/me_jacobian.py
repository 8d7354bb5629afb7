"""Does an analytic Jacobian help CVode on the twin's Model Exchange interface? (issue 26)

fmpy's CVode (fmpy/sundials/__init__.py, CVodeSolver) sets no Jacobian function: BDF with Newton
iterations on SUNDIALS' dense linear solver, whose Jacobian is CVode's own difference quotients
(one right-hand side per state, nx = 14, at each Jacobian evaluation). This script runs fmpy's own
simulate_fmu(fmi_type="ModelExchange", solver="CVode") on the FMI 2.0 twin with fmpy's CVodeSolver
swapped for a subclass that counts and, per variant, gives CVode a Jacobian (CVodeSetJacFn,
fmpy's sundials ctypes libraries):

  dq        CVode's internal difference quotients (fmpy as shipped: the 'without');
  fd        a callback with central differences of fmi2GetDerivatives (2 nx right-hand sides);
  analytic  a callback with the exact Jacobian from physics.py (physics.jacobian's M, C, K with
            each lining's own slip slope negative_damping(F, v_rel_i); a stuck lining's
            acceleration row zero, y_i'' = 0: the state follows the disc): the best any
            fmi2GetDirectionalDerivative of the twin could give CVode;
  columns   analytic, plus one call into the FMU per Jacobian column (fmi2GetDerivatives at y as
            the stand-in of a host's fmi2GetDirectionalDerivative per seed e_j: the same ctypes
            round trip, the twin's work in either a few hundred flops): what a host asking the
            FMU for its Jacobian column by column would pay.

Per case and variant: CVode's steps, right-hand sides (those of the solver, those of its
difference-quotient Jacobian, those of the fd callback), Jacobian evaluations, Newton iterations
and convergence failures, error-test failures, events, and the wall time (median of --repeat
interleaved runs), and the largest deviation from the dq run on the output grid.

    python benchmarks/me_jacobian.py --fmu DiscBrake7DOF-native.fmu [--cases ...] [--repeat 3]
"""
from __future__ import annotations

import argparse
import ctypes
import json
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from discbrake7dof import physics  # noqa: E402
from harness.simulation.fmu import ME_RELATIVE_TOLERANCE  # noqa: E402
from harness.validation import reference_set  # noqa: E402

PAPER_CASES = ("paper_150rpm_500N", "paper_150rpm_1000N", "paper_15rpm_500N")
VARIANTS = ("dq", "fd", "analytic", "columns")
COUNTERS = ("Steps", "RhsEvals", "LinRhsEvals", "JacEvals", "NonlinSolvIters", "NonlinSolvConvFails",
            "ErrTestFails", "LinSolvSetups")


def _sundials():
    from fmpy.sundials import libraries as L
    from fmpy.sundials.sundials_types import realtype

    lib = L.sundials_cvode
    jac_type = ctypes.CFUNCTYPE(ctypes.c_int, realtype, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,
                                ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p)
    lib.CVodeSetJacFn.argtypes = [ctypes.c_void_p, jac_type]
    lib.CVodeSetJacFn.restype = ctypes.c_int
    for name in COUNTERS:
        f = getattr(lib, f"CVodeGetNum{name}")
        f.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_long)]
        f.restype = ctypes.c_int
    data = L.sundials_sunmatrixdense.SUNDenseMatrix_Data
    data.argtypes = [ctypes.c_void_p]
    data.restype = ctypes.POINTER(ctypes.c_double)
    nv = L.sundials_nvecserial.N_VGetArrayPointer_Serial
    nv.argtypes = [ctypes.c_void_p]
    nv.restype = ctypes.POINTER(ctypes.c_double)
    return lib, jac_type, data, nv


class Measured:
    """Counters of one run: CVode's, summed over its re-initializations at events."""

    def __init__(self):
        self.counts = dict.fromkeys(COUNTERS, 0)
        self.rhs_calls = 0  # every fmi2GetDerivatives of the solver (CVode's and its DQ Jacobian's)
        self.fd_rhs = 0     # fmi2GetDerivatives in the callback (fd, columns)
        self.jac_calls = 0
        self.reinits = 0


def make_solver_class(variant: str, fmu, vr: dict, p: physics.Parameters, m: Measured):
    from fmpy.sundials import CVodeSolver

    lib, jac_type, dense_data, nv_data = _sundials()
    nx = 14

    def read_counters(mem):
        v = ctypes.c_long()
        for name in COUNTERS:
            getattr(lib, f"CVodeGetNum{name}")(mem, ctypes.byref(v))
            m.counts[name] += v.value

    def jac_fd(t, y, fy, J, user, t1, t2, t3):
        m.jac_calls += 1
        x = np.ctypeslib.as_array(nv_data(y), (nx,)).copy()
        nominal = np.array(solver_ref[0].npabstol) / solver_ref[0].reltol
        A = np.ctypeslib.as_array(dense_data(J), (nx * nx,)).reshape(nx, nx)  # column-major: A[j] column j
        xp = (ctypes.c_double * nx)()
        dxp, dxm = (ctypes.c_double * nx)(), (ctypes.c_double * nx)()
        for j in range(nx):
            h = 1e-6 * max(abs(x[j]), nominal[j])
            xp[:] = list(x)
            xp[j] = x[j] + h
            fmu.setContinuousStates(xp, nx)
            fmu.getDerivatives(dxp, nx)
            xp[j] = x[j] - h
            fmu.setContinuousStates(xp, nx)
            fmu.getDerivatives(dxm, nx)
            A[j, :] = (np.asarray(dxp) - np.asarray(dxm)) / (2 * h)
        m.fd_rhs += 2 * nx
        xp[:] = list(x)
        fmu.setContinuousStates(xp, nx)
        return 0

    def jac_analytic(t, y, fy, J, user, t1, t2, t3):
        m.jac_calls += 1
        x = np.ctypeslib.as_array(nv_data(y), (nx,))
        pressure, Omega = fmu.getReal([vr["brake_pressure"], vr["disc_speed"]])
        F = physics.clamp_force(pressure, p)
        stuck = fmu.getInteger([vr["stuck1"], vr["stuck2"]])
        M, C, K = physics.mass_damping_stiffness(F, 0.0, p)  # friction slope added per lining below
        A = np.zeros((nx, nx))
        A[:7, 7:] = np.eye(7)
        A[7:, :7] = -np.asarray(K) / np.asarray(M)[:, None]
        A[7:, 7:] = -np.asarray(C) / np.asarray(M)[:, None]
        for i in range(2):
            v_rel = physics.relative_speed(Omega, x[7 + i], p)
            A[7 + i, 7 + i] += (physics.negative_damping(F, v_rel, p) - physics.negative_damping(F, 0.0, p)) / M[i]
            if stuck[i]:
                A[7 + i, :] = 0.0  # y_i'' = 0: the lining moves with the disc surface
        np.ctypeslib.as_array(dense_data(J), (nx * nx,))[:] = A.T.ravel()  # column-major
        if variant == "columns":
            xs = (ctypes.c_double * nx)(*x)
            d = (ctypes.c_double * nx)()
            fmu.setContinuousStates(xs, nx)
            for _ in range(nx):
                fmu.getDerivatives(d, nx)
            m.fd_rhs += nx
        return 0

    solver_ref = []

    class Counting(CVodeSolver):
        def __init__(self, *a, **k):
            super().__init__(*a, **k)
            solver_ref.append(self)
            if variant != "dq":
                self.jac_ = jac_type(jac_fd if variant == "fd" else jac_analytic)  # analytic, columns
                assert lib.CVodeSetJacFn(self.cvode_mem, self.jac_) == 0

        def f(self, t, y, ydot, user_data):
            m.rhs_calls += 1
            return super().f(t, y, ydot, user_data)

        def reset(self, time):
            read_counters(self.cvode_mem)
            m.reinits += 1
            super().reset(time)

        def finish(self):
            read_counters(self.cvode_mem)

    return Counting, solver_ref


def run(fmu_path: Path, case, variant: str):
    import fmpy.sundials
    from fmpy import extract, read_model_description, simulate_fmu
    from fmpy.fmi2 import FMU2Model

    md = read_model_description(str(fmu_path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipdir = extract(str(fmu_path))
    fmu = FMU2Model(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.modelExchange.modelIdentifier,
                    instanceName="jac")
    fmu.instantiate()
    m = Measured()
    cls, made = make_solver_class(variant, fmu, vr, case.params(), m)
    original = fmpy.sundials.CVodeSolver
    fmpy.sundials.CVodeSolver = cls
    try:
        t0 = time.perf_counter()
        res = simulate_fmu(unzipdir, fmi_type="ModelExchange", solver="CVode",
                           relative_tolerance=ME_RELATIVE_TOLERANCE, stop_time=case.stop_time,
                           output_interval=case.step_size, start_values=case.start_values(),
                           output=["y1", "v_y1", "a_y1", "a_x1"], record_events=True,
                           model_description=md, fmu_instance=fmu)
        wall = time.perf_counter() - t0
        made[0].finish()
    finally:
        fmpy.sundials.CVodeSolver = original
        fmu.freeInstance()  # simulate_fmu has terminated it
        import shutil
        shutil.rmtree(unzipdir, ignore_errors=True)
    t = res["time"]
    events = int(np.count_nonzero(np.diff(t) == 0.0))
    grid = res[np.searchsorted(t, np.round(np.arange(0, case.stop_time + 0.5 * case.step_size,
                                                     case.step_size), 12), side="right") - 1]
    return {"wall_s": wall, "events": events, "rhs_calls": m.rhs_calls, "fd_rhs": m.fd_rhs,
            "jac_calls": m.jac_calls, "reinits": m.reinits, **m.counts}, grid


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--fmu", required=True, help="the twin's FMI 2.0 build (build_fmu.py --native)")
    ap.add_argument("--cases", nargs="*", default=list(PAPER_CASES))
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", help="write the results here")
    a = ap.parse_args(argv)
    fmu = Path(a.fmu)
    out = {"load_average": os.getloadavg(), "relative_tolerance": ME_RELATIVE_TOLERANCE, "cases": {}}
    for name in a.cases:
        case = reference_set.CASES_BY_NAME[name]
        if case.breakpoints is not None:
            ap.error(f"{name}: time-varying inputs; this script runs the constant-input cases")
        walls = {v: [] for v in VARIANTS}
        stats, grids = {}, {}
        for _ in range(a.repeat):  # interleaved: the variants see the same load
            for v in VARIANTS:
                s, g = run(fmu, case, v)
                walls[v].append(s["wall_s"])
                stats[v], grids[v] = s, g
        for v in VARIANTS:
            stats[v]["wall_s"] = statistics.median(walls[v])
            stats[v]["max_dev_from_dq"] = {
                s: float(np.max(np.abs(grids[v][s] - grids["dq"][s])) / max(np.max(np.abs(grids["dq"][s])), 1e-300))
                for s in ("y1", "v_y1", "a_y1", "a_x1")}
        out["cases"][name] = stats
        print(name)
        for v in VARIANTS:
            s = stats[v]
            print(f"  {v:9s} steps {s['Steps']:6d}  rhs {s['rhs_calls']:7d} (CVode {s['RhsEvals']}, DQ-Jacobian "
                  f"{s['LinRhsEvals']}, in the callback {s['fd_rhs']})  jac {s['JacEvals']:5d}  newton {s['NonlinSolvIters']:6d} "
                  f"conv-fails {s['NonlinSolvConvFails']:4d}  err-fails {s['ErrTestFails']:4d}  events "
                  f"{s['events']:4d}  wall {s['wall_s']:.2f} s  max dev {max(s['max_dev_from_dq'].values()):.1e}")
    out["load_average_end"] = os.getloadavg()
    print(f"load average {out['load_average']} -> {out['load_average_end']}")
    if a.json:
        Path(a.json).write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
