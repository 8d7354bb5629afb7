"""Live stability outputs: the FMU's plain-Python eigenvalues against numpy's.

discbrake7dof.stability (standard library only, runs inside the FMU) is compared
with numpy.linalg.eigvals of physics.jacobian over the paper's grid, a finer grid
and non-symmetric parameters; then the FMU's outputs n_unstable, growth_rate and
unstable_frequency are checked at a few operating points, including input steps
during one run (the slave caches the result per (F, Omega)).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from discbrake7dof import physics
from discbrake7dof import stability as live
from discbrake7dof.physics import DEFAULT, RPM
from harness.analysis import linear
from harness.paper import PAPER_FORCES, PAPER_SPEEDS

REL = 1e-8


def numpy_summary(eigs):
    eigs = np.asarray(eigs)
    k = int(np.argmax(eigs.real))
    n = int(np.sum(eigs.real > 1e-9))
    return n, float(eigs[k].real), float(abs(eigs[k].imag) / (2 * np.pi)) if n else 0.0


def stuck_eigenvalues_numpy(F, p):
    """numpy eigenvalues with the linings' tangential DOFs (0, 1) held: 5 DOFs, 10 states
    (harness.analysis.linear.stuck_eigenvalues, the harness's numpy solve)."""
    return linear.stuck_eigenvalues(F, p)


def assert_same(F, Omega, p, ref):
    """Every numpy eigenvalue has a plain-Python partner within REL * |lambda|, and the summaries match."""
    mine = np.array(live.eigenvalues(F, Omega, p))
    ref = np.asarray(ref)
    assert mine.size == ref.size
    scale = np.max(np.abs(ref))
    used = set()
    for lam in ref:  # greedy one-to-one matching
        d = np.abs(mine - lam)
        d[list(used)] = np.inf
        k = int(np.argmin(d))
        used.add(k)
        assert d[k] <= REL * max(abs(lam), 1e-3 * scale), (F, Omega, lam, mine[k])
    n, g, f = live.live_outputs(F, Omega, p)
    n_ref, g_ref, f_ref = numpy_summary(ref)
    assert n == n_ref, (F, Omega)
    assert abs(g - g_ref) <= REL * scale, (F, Omega, g, g_ref)
    assert f == pytest.approx(f_ref, rel=REL, abs=REL * scale), (F, Omega)


NONSYM = DEFAULT.with_values(m2=0.45, c2=38.0)
NONSYM_2 = DEFAULT.with_values(m1=0.30, m2=0.42, k6=1.2e6, c6=70.0)


@pytest.mark.parametrize("p", [DEFAULT, NONSYM, NONSYM_2], ids=["symmetric", "m2_c2", "m1_m2_k6_c6"])
@pytest.mark.parametrize("forces,speeds", [
    (PAPER_FORCES, PAPER_SPEEDS),
    (tuple(np.linspace(0.0, 2500.0, 26)), tuple(np.linspace(0.5, 400.0, 12))),
], ids=["paper_grid", "fine_grid"])
def test_pure_python_eigenvalues_match_numpy(p, forces, speeds):
    for v in speeds:
        for F in forces:
            Omega = v * RPM
            assert_same(F, Omega, p, linear.eigenvalues(F, Omega, p))


def test_counts_and_frequency_match_harness_spectrum():
    unstable = 0
    for v in PAPER_SPEEDS:
        for F in PAPER_FORCES:
            s = linear.spectrum(F, v, DEFAULT)
            n, g, f = live.live_outputs(F, v * RPM, DEFAULT)
            assert (n, ) == (s.n_unstable, )
            assert g == pytest.approx(s.growth_rate, abs=1e-8 * 2 * math.pi * s.frequency)
            # unstable_frequency: the least-stable mode's while it is unstable, else 0
            assert f == (pytest.approx(s.frequency, rel=1e-8) if n else 0.0)
            unstable += n > 0
    assert unstable > 0  # the grid has unstable cells: the comparison means something


def test_symmetric_split_is_used_and_nonsymmetric_differs():
    # the symmetric split and the general solver agree where both apply ...
    M, C, K = physics.mass_damping_stiffness(1000.0, 15 * RPM, DEFAULT)
    m, c, k = live._block(M, C, K, (0, 1, 2))
    general = sorted(live._aberth(m, c, k, {}), key=lambda z: (round(z.real, 6), z.imag))
    split = sorted(live._qep_split(M, C, K, (0, 1, 2), (0, 1), {}), key=lambda z: (round(z.real, 6), z.imag))
    assert np.allclose(general, split, rtol=1e-9)
    # ... and a non-symmetric parameter set really changes the answer
    assert live.live_outputs(1000.0, 15 * RPM, NONSYM) != live.live_outputs(1000.0, 15 * RPM, DEFAULT)


@pytest.mark.parametrize("p", [DEFAULT, NONSYM])
def test_zero_speed_is_the_stuck_system(p):
    for F in (100.0, 500.0, 1500.0):
        assert live.is_stuck(F, 0.0)
        assert_same(F, 0.0, p, stuck_eigenvalues_numpy(F, p))
        n, g, f = live.live_outputs(F, 0.0, p)
        assert n == 0 and g < 0
    # no clamp force: no friction, the sliding linearization (friction slope 0) applies
    assert not live.is_stuck(0.0, 0.0)
    assert_same(0.0, 0.0, p, linear.eigenvalues(0.0, 0.0, p))


# --------------------------------------------------------------------------- through the FMU

LIVE = ["n_unstable", "growth_rate", "unstable_frequency"]


def test_fmu_declares_live_outputs(runner, fmu_path):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmu_path)) == []
    v = runner.variables
    assert v["n_unstable"].type == "Integer" and v["n_unstable"].causality == "output"
    assert v["growth_rate"].unit == "1/s" and v["growth_rate"].causality == "output"
    assert v["unstable_frequency"].unit == "Hz"
    assert "stick" in v["n_unstable"].description  # zero-speed behaviour is documented


@pytest.mark.parametrize("F,rpm,pars", [
    (500.0, 150.0, {}), (1000.0, 150.0, {}), (1500.0, 15.0, {}), (500.0, 15.0, {}),
    (800.0, 0.0, {}), (1000.0, 42.0, {"m2": 0.45, "c2": 38.0}),
])
def test_fmu_live_outputs_equal_numpy(runner, F, rpm, pars):
    from harness.simulation.fmu import operating_point_start_values

    p = DEFAULT.with_values(**pars)
    start = dict(pars)
    start.update(operating_point_start_values(F=F, rpm=rpm, p=DEFAULT))
    res = runner.run(start, stop_time=0.01, output_interval=1e-3, outputs=LIVE)
    Omega = rpm * RPM
    ref = stuck_eigenvalues_numpy(F, p) if live.is_stuck(F, Omega) else linear.eigenvalues(F, Omega, p)
    n_ref, g_ref, f_ref = numpy_summary(ref)
    scale = float(np.max(np.abs(ref)))
    for row in res:  # constant inputs: the same values at every communication point
        assert int(row["n_unstable"]) == n_ref
        assert abs(row["growth_rate"] - g_ref) <= REL * scale
        assert row["unstable_frequency"] == pytest.approx(f_ref, rel=REL)


def test_fmu_live_outputs_follow_input_steps(runner):
    """Steps in pressure and speed during one run: the cached values must be recomputed."""
    A = DEFAULT.A_piston
    segments = [(0.00, 500.0, 150.0), (0.02, 1000.0, 150.0), (0.04, 1000.0, 15.0),
                (0.06, 1000.0, 0.0), (0.08, 300.0, 250.0)]
    rows = []
    for k, (t0, F, rpm) in enumerate(segments):
        t1 = segments[k + 1][0] if k + 1 < len(segments) else 0.1
        rows += [(t0, F / A, rpm * RPM), (t1, F / A, rpm * RPM)]
    sig = np.array(rows, dtype=[("time", float), ("brake_pressure", float), ("disc_speed", float)])
    res = runner.run(None, stop_time=0.1, output_interval=1e-3, input_signals=sig, outputs=LIVE)
    seen = set()
    for t0, F, rpm in segments:
        mid = np.argmin(np.abs(res["time"] - (t0 + 0.01)))
        Omega = rpm * RPM
        ref = stuck_eigenvalues_numpy(F, DEFAULT) if Omega == 0 else linear.eigenvalues(F, Omega, DEFAULT)
        n_ref, g_ref, f_ref = numpy_summary(ref)
        assert int(res["n_unstable"][mid]) == n_ref, (t0, F, rpm)
        assert res["growth_rate"][mid] == pytest.approx(g_ref, abs=1e-6), (t0, F, rpm)
        assert res["unstable_frequency"][mid] == pytest.approx(f_ref, rel=1e-8), (t0, F, rpm)
        seen.add(n_ref)
    assert len(seen) >= 3  # the steps really changed the stability


def test_no_clamp_force_with_unbounded_friction_slope():
    """delta < 1: the friction slope is unbounded at Omega = 0, but with F = 0 it is multiplied
    by zero; the outputs stay finite and equal the frictionless system's eigenvalues."""
    p = DEFAULT.with_values(delta=0.5)
    n, g, f = live.live_outputs(0.0, 0.0, p)
    ref = linear.eigenvalues(0.0, 100.0 * RPM, p)  # F = 0: independent of the speed
    assert (n, g, f) == pytest.approx(numpy_summary(ref), rel=1e-8)
    assert math.isfinite(g) and math.isfinite(f)
