"""Asymmetric and non-default brakes as a test dimension of the physics core.

Every other core test runs with m1 == m2, the paper's friction fit and delta = 1, where
a lining-1 mass in lining 2's row, or a slip in the stepper's delta != 1 branch, changes
nothing. Here the stepper's output row, the stepper's motion (y and x), the Jacobian and
the live eigenvalues are checked for brakes with m1 != m2, other Stribeck parameters and
delta != 1 (above and below 1), against independent evaluations:

* eq. 1 evaluated by discbrake7dof.physics (y_accelerations, x_accelerations, friction_force);
* a tight scipy DOP853 integration of physics.rhs (the stepper shares no stepping with it);
* central finite differences of physics.rhs (for the Jacobian);
* numpy.linalg.eigvals of the Jacobian (for the plain-Python live eigenvalues).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from discbrake7dof import physics, stepper
from discbrake7dof import stability as live
from discbrake7dof.physics import DEFAULT, RPM
from harness.analysis import linear
from harness.analysis import boundary

pytestmark = pytest.mark.core

#: brakes with unequal linings and non-default friction; each changes every lining-specific term
BRAKES = {
    # heavier outer lining, a steeper Stribeck curve with delta > 1
    "heavy_outer_delta1.4": DEFAULT.with_values(m1=0.30, m2=0.42, mu_c=0.31, delta_mu=0.18,
                                                 omega_s=200 * RPM, delta=1.4),
    # heavier inner lining, delta < 1, other y-stiffness/damping and radius
    "heavy_inner_delta0.7": DEFAULT.with_values(m1=0.47, m2=0.28, mu_c=0.22, delta_mu=0.25,
                                                 omega_s=120 * RPM, delta=0.7, c2=41.0,
                                                 k6=1.2e6, R_E=0.105),
    # delta = 1 (the stepper's closed-form branch) with unequal linings and another fit
    "unequal_delta1": DEFAULT.with_values(m1=0.40, m2=0.33, mu_c=0.35, delta_mu=0.10,
                                           omega_s=300 * RPM, c1=8.0, c3=22.0, k3=6.0e5),
}
IDS = list(BRAKES)
PARS = list(BRAKES.values())

A_NAMES = ("a_y1", "a_y2", "a_yc", "a_x1", "a_x2", "a_xc", "a_xd")


def expected_row(z, F, Omega, p):
    """The output row by the physics module (eq. 1 with the friction of eq. 7) while sliding."""
    y1, y2, yc, x1, x2, xc, xd, u1, u2, uc, w1, w2, wc, wd = z
    Ff = [physics.friction_force(F, Omega, u, p) for u in (u1, u2)]
    ay = physics.y_accelerations(y1, y2, yc, u1, u2, uc, *Ff, p)
    ax = physics.x_accelerations(x1, x2, xc, xd, w1, w2, wc, wd, F, p)
    row = dict(zip(A_NAMES, (*ay, *ax)))
    row.update(zip(physics.COORDINATES, z[:7]))
    row.update(zip(("v_" + q for q in physics.COORDINATES), z[7:]))
    row.update(Ff1=Ff[0], Ff2=Ff[1], mu1=abs(Ff[0]) / F, mu2=abs(Ff[1]) / F)
    return row


def assert_row(row, expected, F, p):
    assert set(row) == set(expected)
    for name, value in expected.items():
        scale = max(abs(value), 1e-3 * F / min(p.m1, p.m2) if name.startswith("a_") else 0.0)
        assert row[name] == pytest.approx(value, rel=1e-12, abs=1e-12 * scale), name


# --------------------------------------------------------------------------- output row

@pytest.mark.parametrize("p", PARS, ids=IDS)
@pytest.mark.parametrize("F, rpm", [(800.0, 120.0), (350.0, -40.0), (1500.0, 7.0)])
def test_stepper_output_row_is_eq1_for_asymmetric_brakes(p, F, rpm):
    """Random sliding states, with either lining faster or slower than the disc surface."""
    rng = np.random.default_rng(11)
    integ = stepper.StickSlipIntegrator(p)
    Omega = rpm * RPM
    V = Omega * p.R_E
    signs = set()
    for _ in range(24):
        z = list(rng.normal(scale=1e-5, size=14))
        # lining velocities around the disc surface speed: slip of both signs, small and large
        z[7], z[8] = V * (1 + rng.uniform(-1.5, 1.5, size=2))
        integ.set_initial(z)
        row = dict(zip(stepper.OUTPUT_NAMES, integ.outputs(F, Omega)))
        assert_row(row, expected_row(z, F, Omega, p), F, p)
        signs.update(integ.modes)
    assert signs == {1, -1}  # both sliding directions were exercised


# --------------------------------------------------------------------------- the motion

def reference_motion(z0, F, Omega, p, t_end, t_eval):
    """physics.rhs integrated by scipy DOP853 at tight tolerances (sliding only)."""
    sol = solve_ivp(lambda t, z: physics.rhs(z, F, Omega, p), (0.0, t_end), z0, method="DOP853",
                    rtol=1e-12, atol=1e-16, t_eval=t_eval)
    assert sol.success
    return sol.y.T


@pytest.mark.parametrize("p", PARS, ids=IDS)
def test_stepper_motion_equals_integrated_eq1(p):
    """20 ms of sliding motion about the equilibrium (no stick/slip events): the stepper's
    y-motion (per-mode friction closure) and x-motion (exact ZOH transition) against a tight
    integration of physics.rhs. Unequal linings and delta != 1 enter every row."""
    F, Omega = 900.0, 60 * RPM
    rng = np.random.default_rng(5)
    z0 = np.array(physics.equilibrium(F, Omega, p))
    z0[:7] += rng.normal(scale=2e-6, size=7)
    z0[7:] += rng.normal(scale=2e-3, size=7)
    dt, n = 1e-3, 20
    ref = reference_motion(z0, F, Omega, p, n * dt, np.arange(1, n + 1) * dt)
    integ = stepper.StickSlipIntegrator(p, max_step=2e-5)
    integ.set_initial(z0)
    dev = z0 - np.array(physics.equilibrium(F, Omega, p))
    scale = np.abs(dev).reshape(2, 7).max(axis=1).repeat(7) * 50  # displacement / velocity scale
    for k in range(n):
        integ.advance(dt, F, Omega)
        got = np.array(integ.state())
        assert integ.modes == [1, 1]
        err = np.abs(got - ref[k])
        # RK4 at 2e-5 s is accurate to ~1e-9 of the motion; a 0.1 % slip in the friction law
        # or a swapped lining mass moves it by > 1e-5
        assert np.all(err <= 1e-7 * scale), (k, err / scale)
    assert integ.n_events == 0


@pytest.mark.parametrize("p", PARS, ids=IDS)
def test_x_block_motion_is_exact_for_unequal_linings(p):
    """The clamp-force step from rest, and a random start, through the x-block's ZOH
    transition: equal to the integrated x rows of eq. 1 at steps that are not multiples of
    each other. With m1 != m2 the force entries 1/m1 and 1/m2 differ."""
    rng = np.random.default_rng(2)
    F = 700.0
    for X0 in (np.zeros(8), np.concatenate([rng.normal(scale=1e-5, size=4), rng.normal(scale=1e-2, size=4)])):
        sol = solve_ivp(lambda t, X: list(X[4:]) + list(physics.x_accelerations(*X, F, p)),
                        (0.0, 0.06), X0, method="DOP853", rtol=1e-12, atol=1e-18, dense_output=True)
        xb = stepper.XBlock(p)
        scale = np.abs(sol.y).max(axis=1)
        t, X = 0.0, list(X0)
        for h in (2.5e-4, 1e-3, 3.7e-3, 1e-2, 2.5e-4, 3.5e-2):
            X, acc_after = xb.stepper(h)(X, F)
            t += h
            assert np.all(np.abs(np.array(X) - sol.sol(t)) <= 1e-8 * scale), (h, t)
            # the step also gives the accelerations at its end, as the continuous-time rows do
            assert acc_after == xb.accelerations()(X, F)
        # the continuous-time rows the output a_x* come from
        acc = xb.accelerations()(X, F)
        assert acc == pytest.approx(physics.x_accelerations(*X, F, p), rel=1e-12, abs=1e-12 * F / p.m1)
    # the lining displacements really are asymmetric early on (the test distinguishes m1, m2)
    X, _ = stepper.XBlock(p).stepper(2e-4)([0.0] * 8, F)
    assert abs(X[0] + X[1]) > 1e-3 * abs(X[1])


# --------------------------------------------------------------------------- linearization

def fd_jacobian(F, Omega, p):
    z0 = np.array(physics.equilibrium(F, Omega, p))
    J = np.empty((14, 14))
    for j in range(14):
        h = 1e-7 if j < 7 else 1e-7 * p.R_E * min(abs(Omega), p.omega_s)
        e = np.zeros(14)
        e[j] = h
        J[:, j] = (np.array(physics.rhs(z0 + e, F, Omega, p)) - np.array(physics.rhs(z0 - e, F, Omega, p))) / (2 * h)
    return J


@pytest.mark.parametrize("p", PARS, ids=IDS)
@pytest.mark.parametrize("F, rpm", [(800.0, 60.0), (400.0, -150.0), (1200.0, 20.0)])
def test_jacobian_matches_finite_differences_for_asymmetric_brakes(p, F, rpm):
    A = np.array(physics.jacobian(F, rpm * RPM, p))
    J = fd_jacobian(F, rpm * RPM, p)
    # element-wise: every nonzero entry, scaled by its row (rows are divided by different masses)
    row_scale = np.abs(A).max(axis=1, keepdims=True)
    assert np.all(np.abs(J - A) <= 1e-6 * row_scale)
    # the friction slope really is there (negative damping on both lining rows)
    n = physics.negative_damping(F, rpm * RPM, p)
    assert n > 0
    for i, m in ((7, p.m1), (8, p.m2)):
        assert A[i][i] == pytest.approx(-(p.c2 - n) / m, rel=1e-12)
        assert J[i][i] == pytest.approx(A[i][i], abs=1e-6 * p.c2 / m)


@pytest.mark.parametrize("p", PARS, ids=IDS)
def test_equilibrium_is_a_rest_point_for_asymmetric_brakes(p):
    for F, rpm in ((800.0, 60.0), (300.0, -250.0), (1500.0, 5.0)):
        z = physics.equilibrium(F, rpm * RPM, p)
        dz = physics.rhs(z, F, rpm * RPM, p)
        assert max(abs(v) for v in dz) < 1e-9 * F / min(p.m1, p.m2)


# --------------------------------------------------------------------------- live stability

@pytest.mark.parametrize("p", PARS, ids=IDS)
def test_live_eigenvalues_match_numpy_for_asymmetric_brakes(p):
    for rpm in (3.0, 25.0, 83.0, 150.0, -250.0):
        for F in (0.0, 300.0, 700.0, 1000.0, 1500.0, 2500.0):
            Omega = rpm * RPM
            ref = linear.eigenvalues(F, Omega, p)
            mine = np.array(live.eigenvalues(F, Omega, p))
            assert mine.size == 14
            scale = np.abs(ref).max()
            for lam in ref:  # each numpy eigenvalue has a partner
                assert np.min(np.abs(mine - lam)) <= 1e-8 * max(abs(lam), 1e-3 * scale), (F, rpm, lam)
            n, g, f = live.live_outputs(F, Omega, p)
            s = linear.spectrum(F, rpm, p)
            assert n == s.n_unstable, (F, rpm)
            assert g == pytest.approx(s.growth_rate, abs=1e-8 * scale)
            # unstable_frequency: the least-stable mode's while unstable, else 0
            assert f == (pytest.approx(s.frequency, rel=1e-8, abs=1e-8 * scale) if n else 0.0)


@pytest.mark.parametrize("p", [DEFAULT] + PARS, ids=["default"] + IDS)
@pytest.mark.parametrize("rpm", [25.0, 150.0])
def test_live_count_just_across_the_boundary(p, rpm):
    """n_unstable of the live eigenvalues at F_crit (1 -+ 1e-4): 0 then 2 (and 2 then 4 at the
    second boundary), as harness.analysis.linear counts them. The growth rate there is
    ~4e-4 1/s, so the count depends on the zero threshold being small."""
    for level in (2, 4):
        fc = boundary.critical_force(rpm, level, p=p)
        assert math.isfinite(fc) and 0 < fc < 5000
        below, above = fc * (1 - 1e-4), fc * (1 + 1e-4)
        n_below, g_below, _ = live.live_outputs(below, rpm * RPM, p)
        n_above, g_above, _ = live.live_outputs(above, rpm * RPM, p)
        assert (n_below, n_above) == (level - 2, level)
        assert n_below == linear.spectrum(below, rpm, p).n_unstable
        assert n_above == linear.spectrum(above, rpm, p).n_unstable
        if level == 2:
            assert g_below < 0 < g_above
            assert abs(g_above) < 1e-2  # really close to the boundary
