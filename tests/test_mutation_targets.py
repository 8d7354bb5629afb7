"""Tests aimed at one-line slips of the core that the rest of the suite let through (issue 13).

Each test names the slip it is meant to catch; each was tried (the line edited in a copy of
the core, the test run and seen to fail, the line restored). docs/mutation.md lists what
mutmut still finds.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from discbrake7dof import physics, stepper
from discbrake7dof import stability as live
from discbrake7dof.physics import DEFAULT, RPM
from harness.analysis import linear
from harness.analysis import scipy_reference as reference
from harness.analysis import boundary

pytestmark = pytest.mark.core

ASYM = DEFAULT.with_values(m1=0.30, m2=0.42, mu_c=0.31, delta_mu=0.18, omega_s=200 * RPM, delta=1.4)


# --------------------------------------------------------------------------- substeps

def substeps_of(dt, max_step, p=DEFAULT):
    """Substeps the integrator takes for one communication step dt (no events: F = 0)."""
    integ = stepper.StickSlipIntegrator(p, max_step=max_step)
    integ.set_initial([0.0] * 14)
    integ.advance(dt, 0.0, 50 * RPM)
    assert integ.n_events == 0
    return integ.n_substeps


@pytest.mark.parametrize("dt, max_step, n", [
    (2.5e-4, 1e-4, 3),      # not a multiple: 3 substeps of 8.3e-5 s, not 2 of 1.25e-4 s
    (1.5e-4, 1e-4, 2),
    (1.0001e-4, 1e-4, 2),
    (9.99e-4, 1e-4, 10),
    (3.3e-3, 4e-4, 9),
    (5e-5, 1e-4, 1),        # shorter than max_step: one substep
])
def test_substeps_never_exceed_max_step(dt, max_step, n):
    """Slip: substep count int() instead of ceil() (substeps longer than max_step)."""
    got = substeps_of(dt, max_step)
    assert got == n
    assert dt / got <= max_step


@pytest.mark.parametrize("dt, n", [
    (1e-3, 10), (1e-4, 1), (2e-4, 2),
    ((0.3 + 1e-3) - 0.3, 10),   # a host's dt: a difference of time points, a few ulp off
    ((7.0 + 2e-4) - 7.0, 2),
])
def test_a_multiple_of_max_step_gets_no_extra_substep(dt, n):
    """Slip: the 1e-9 guard of the ceil dropped or its sign flipped (an extra substep)."""
    assert abs(dt - n * 1e-4) < 1e-12 * n  # the premise: dt is n max_steps up to rounding
    assert substeps_of(dt, 1e-4) == n


# --------------------------------------------------------------------------- linear.spectrum

def top_eigenvalue(F, rpm, p):
    lam = np.linalg.eigvals(np.array(physics.jacobian(F, rpm * RPM, p)))
    return lam[np.argmax(lam.real)], lam


@pytest.mark.parametrize("p", [DEFAULT, ASYM], ids=["default", "asymmetric"])
@pytest.mark.parametrize("rpm", [25.0, 150.0])
def test_damping_ratio_sign_on_both_sides_of_the_boundary(p, rpm):
    """Slip: damping ratio sign flipped (+Re/|lambda|). Positive on the stable side, negative
    on the unstable side, and equal to -Re/|lambda| of the least-stable eigenvalue."""
    fc = boundary.critical_force(rpm, 2, p=p)
    for F, side in ((fc * (1 - 1e-4), +1), (fc * (1 + 1e-4), -1), (0.5 * fc, +1), (2.0 * fc, -1)):
        s = linear.spectrum(F, rpm, p)
        top, lam = top_eigenvalue(F, rpm, p)
        assert math.copysign(1.0, s.damping_ratio) == side, (F, s)
        assert s.damping_ratio == pytest.approx(-top.real / abs(top), rel=1e-6)
        assert s.growth_rate == pytest.approx(top.real, rel=1e-6, abs=1e-9 * abs(top))
        assert s.growth_rate == pytest.approx(linear.growth_rate(F, rpm, p), rel=1e-9, abs=1e-12)
        assert s.frequency == pytest.approx(abs(top.imag) / (2 * math.pi), rel=1e-9)
        assert s.n_unstable == int(np.sum(lam.real > 1e-9))
        assert (s.n_unstable > 0) == (side < 0)
        assert (s.F, s.rpm) == (F, rpm)


def test_spectrum_of_a_well_damped_point():
    s = linear.spectrum(300.0, 250.0, DEFAULT)
    top, _ = top_eigenvalue(300.0, 250.0, DEFAULT)
    assert s.n_unstable == 0 and s.growth_rate < 0 < s.damping_ratio < 1
    assert s.damping_ratio == pytest.approx(-top.real / abs(top), rel=1e-9)
    # the in-phase lining/caliper mode near 78 Hz is the least stable one
    assert 60.0 < s.frequency < 100.0


# --------------------------------------------------------------------------- live threshold

@pytest.mark.parametrize("rpm", [15.0, 83.0, 200.0])
def test_live_n_unstable_just_above_and_below_the_boundary(rpm):
    """Slip: live-stability zero threshold 1e-9 -> 1e-3 (0 instead of 2 just above F_crit)."""
    fc = boundary.critical_force(rpm, 2, p=DEFAULT)
    for F, n in ((fc * (1 - 1e-4), 0), (fc * (1 + 1e-4), 2)):
        got = live.live_outputs(F, rpm * RPM, DEFAULT)
        assert got[0] == n == linear.spectrum(F, rpm, DEFAULT).n_unstable, (F, got)
        assert abs(got[1]) < 1e-3  # the case only means something this close to the boundary


# --------------------------------------------------------------------------- stick-slip

@pytest.mark.parametrize("p", [DEFAULT, ASYM], ids=["default", "asymmetric"])
@pytest.mark.parametrize("F, rpm", [(1500.0, 15.0), (800.0, -3.0)])
def test_stick_slip_from_rest_equals_the_scipy_reference(p, F, rpm):
    """From rest at low speed the linings catch up with the disc within 0.1 ms, stick, and
    break loose again when the springs exceed F mu_s: the stepper's stick/slip events (mode
    logic, event location, stick force) against the independent scipy reference."""
    ref = reference.solve(F, rpm, stop_time=0.06, output_interval=1e-3, p=p)
    integ = stepper.StickSlipIntegrator(p, max_step=1e-5)
    integ.set_initial([0.0] * 14)
    names = list(physics.COORDINATES) + ["v_" + q for q in physics.COORDINATES]
    Z = np.array([ref[q] for q in names]).T
    scale = np.abs(Z).max(axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    stuck = [0, 0]
    for k in range(1, Z.shape[0]):
        integ.advance(1e-3, F, rpm * RPM)
        err = np.abs(np.array(integ.state()) - Z[k]) / scale
        assert err.max() < 1e-6, (k, names[int(err.argmax())], err.max())
        assert [m == stepper.STICK for m in integ.modes] == [bool(ref["stuck1"][k]), bool(ref["stuck2"][k])]
        for i in (0, 1):
            if integ.modes[i] == stepper.STICK:  # a stuck lining moves with the disc surface, exactly
                stuck[i] += 1
                assert integ.state()[7 + i] == rpm * RPM * p.R_E
        row = dict(zip(stepper.OUTPUT_NAMES, integ.outputs(F, rpm * RPM)))
        for name in ("Ff1", "Ff2", "a_y1", "a_y2", "a_yc"):
            assert row[name] == pytest.approx(ref[name][k], rel=1e-5, abs=1e-5 * F), (k, name)
    assert integ.n_events >= 2 and min(stuck) > 0  # both linings stuck at some point


# --------------------------------------------------------------------------- output row corners

def test_output_row_without_clamp_force():
    """F = 0: no friction (Ff = 0, springs and dampers only), and mu_i is the Stribeck
    coefficient the lining would mobilize at its slip speed (not |Ff| / F = 0 / 0)."""
    p = ASYM
    integ = stepper.StickSlipIntegrator(p)
    Omega = 40 * RPM
    z = [2e-6, -1e-6, 5e-7, -3e-6, 2e-6, 1e-7, -2e-7, 0.3 * Omega * p.R_E, 1.9 * Omega * p.R_E,
         1e-3, 2e-3, -1e-3, 5e-4, -5e-4]
    integ.set_initial(z)
    row = dict(zip(stepper.OUTPUT_NAMES, integ.outputs(0.0, Omega)))
    y1, y2, yc, x1, x2, xc, xd, u1, u2, uc, w1, w2, wc, wd = z
    ay = physics.y_accelerations(y1, y2, yc, u1, u2, uc, 0.0, 0.0, p)
    ax = physics.x_accelerations(x1, x2, xc, xd, w1, w2, wc, wd, 0.0, p)
    assert [row[n] for n in ("a_y1", "a_y2", "a_yc")] == pytest.approx(ay, rel=1e-12)
    assert [row[n] for n in ("a_x1", "a_x2", "a_xc", "a_xd")] == pytest.approx(ax, rel=1e-12)
    assert row["Ff1"] == row["Ff2"] == 0.0
    assert row["mu1"] == pytest.approx(physics.stribeck_mu(Omega - u1 / p.R_E, p), rel=1e-12)
    assert row["mu2"] == pytest.approx(physics.stribeck_mu(Omega - u2 / p.R_E, p), rel=1e-12)
    assert row["mu1"] != row["mu2"]


@pytest.mark.parametrize("F", [0.8, 500.0])
def test_output_row_of_a_stuck_lining(F):
    """A lining at the disc surface speed with a spring load within F mu_s sticks: its
    acceleration is 0, its friction output is the stick force, mu = |Ff| / F (also for F < 1 N)."""
    p = ASYM.with_values(R_E=0.125)  # Omega R_E / R_E == Omega exactly: v_rel is exactly 0
    Omega = 16 * RPM
    V = Omega * p.R_E
    load = 0.6 * F * physics.static_mu(p)  # within the stick limit
    z = [load / p.k2, 0.0, 0.0, 0, 0, 0, 0, V, 0.5 * V, V, 0, 0, 0, 0]
    integ = stepper.StickSlipIntegrator(p)
    integ.set_initial(z)
    row = dict(zip(stepper.OUTPUT_NAMES, integ.outputs(F, Omega)))
    assert integ.modes == [stepper.STICK, 1]
    assert row["a_y1"] == 0.0 and row["v_y1"] == V
    assert row["Ff1"] == pytest.approx(load, rel=1e-12)
    assert row["mu1"] == pytest.approx(0.6 * physics.static_mu(p), rel=1e-12)
    assert row["Ff2"] == pytest.approx(physics.friction_force(F, Omega, 0.5 * V, p), rel=1e-12)


@pytest.mark.parametrize("F", [1.0, 600.0])
def test_a_lining_reaching_the_disc_speed_overloaded_slides_through(F):
    """A lining that reaches the disc surface speed while its spring load exceeds F mu_s does
    not stick: it slides on with the friction reversed (mode +1), one event, no stick phase."""
    p = ASYM
    Omega = 15 * RPM
    V = Omega * p.R_E
    load = 1.5 * F * physics.static_mu(p)
    # lining 1 just faster than the disc, pulled back by its spring; caliper moving with it
    z = [load / p.k2, 0.0, 0.0, 0, 0, 0, 0, V * (1 + 1e-5), 0.5 * V, V, 0, 0, 0, 0]
    integ = stepper.StickSlipIntegrator(p)
    integ.set_initial(z)
    integ.refresh_modes(F, Omega)
    assert integ.modes == [-1, 1]
    integ.advance(1e-5, F, Omega)
    assert integ.n_events == 1
    assert integ.modes == [1, 1]
    assert integ.state()[7] < V  # now slower than the disc surface


# --------------------------------------------------------------------------- spectrum corners

def test_spectrum_of_a_free_brake_has_zero_damping_ratio():
    """No springs, dampers or clamp force: every eigenvalue is 0; the damping ratio is 0 by
    convention (no 0/0), the growth rate 0, nothing counts as unstable."""
    free = DEFAULT.with_values(**{f"{k}{i}": 0.0 for k in "kc" for i in range(1, 7)})
    s = linear.spectrum(0.0, 100.0, free)
    assert (s.n_unstable, s.growth_rate, s.frequency, s.damping_ratio) == (0, 0.0, 0.0, 0.0)


def test_spectrum_of_a_soft_brake():
    """Eigenvalues well below 1 rad/s in magnitude: the damping ratio is still -Re/|lambda|."""
    soft = DEFAULT.with_values(**{f"k{i}": getattr(DEFAULT, f"k{i}") * 1e-7 for i in range(1, 7)},
                               **{f"c{i}": getattr(DEFAULT, f"c{i}") * 1e-3 for i in range(1, 7)})
    s = linear.spectrum(0.0, 100.0, soft)
    top, _ = top_eigenvalue(0.0, 100.0, soft)
    assert abs(top) < 1.0
    assert s.damping_ratio == pytest.approx(-top.real / abs(top), rel=1e-9) and s.damping_ratio > 0


# --------------------------------------------------------------------------- live eigenvalue corners

def assert_live_equals_numpy(F, Omega, p, ref=None):
    ref = np.asarray(linear.eigenvalues(F, Omega, p) if ref is None else ref)
    mine = np.array(live.eigenvalues(F, Omega, p))
    assert mine.size == ref.size
    scale = max(np.abs(ref).max(), 1.0)
    for lam in ref:
        assert np.min(np.abs(mine - lam)) <= 1e-8 * max(abs(lam), 1e-3 * scale), (F, Omega, lam, mine)
    return mine


@pytest.mark.parametrize("F", [0.0, 400.0, 1200.0])
def test_live_eigenvalues_of_an_overdamped_brake(F):
    """Heavy lining and caliper damping: the anti-phase lining mode (the closed-form quadratic
    of the symmetric split) and the stuck caliper mode are overdamped, with real roots."""
    p = DEFAULT.with_values(c2=5.0e4, c6=2.0e5, c3=3.0e4)
    mine = assert_live_equals_numpy(F, 60 * RPM, p)
    assert np.sum(np.abs(mine.imag) < 1e-9 * np.abs(mine)) >= 2  # real roots were needed
    if F > 0:  # stuck: caliper y alone (a quadratic) plus the x-block
        M, C, K = physics.mass_damping_stiffness(F, 0.0, p)
        keep = [2, 3, 4, 5, 6]
        Mi = np.diag([1.0 / M[i] for i in keep])
        A = np.block([[np.zeros((5, 5)), np.eye(5)],
                      [-Mi @ np.array(K)[np.ix_(keep, keep)], -Mi @ np.array(C)[np.ix_(keep, keep)]]])
        assert_live_equals_numpy(F, 0.0, p, np.linalg.eigvals(A))


def test_live_eigenvalues_of_a_free_brake():
    """No springs or dampers: zero roots (the quadratic's q == 0 case), no division by zero."""
    free = DEFAULT.with_values(**{f"{k}{i}": 0.0 for k in "kc" for i in range(1, 7)})
    mine = np.array(live.eigenvalues(0.0, 50 * RPM, free))
    assert mine.size == 14 and np.all(np.abs(mine) < 1e-6)
    n, g, f = live.live_outputs(0.0, 50 * RPM, free)
    assert n == 0 and abs(g) < 1e-6 and f < 1e-6


def test_live_eigenvalues_of_a_nearly_critically_damped_lining_mode():
    """Anti-phase mode m s^2 + c2 s + k2 with a discriminant just above 0 (c2^2 - 4 m k2 =
    1e-4 (N.s/m)^2): two close real roots, not a complex pair."""
    p = DEFAULT.with_values(m1=1.0, m2=1.0, c2=1.0, k2=0.249975)
    mine = assert_live_equals_numpy(0.0, 50 * RPM, p)
    for root in (-0.505, -0.495):  # -c2/2 -+ sqrt(1e-4)/2, real
        k = int(np.argmin(np.abs(mine - root)))
        assert abs(mine[k] - root) < 1e-9 and mine[k].imag == 0.0


# --------------------------------------------------------------------------- event location cost

def counted_run(p, F, rpm, T=0.06, dt=1e-3):
    """Run from rest; count every RK4 step evaluation (substeps and event re-integrations)."""
    integ = stepper.StickSlipIntegrator(p, max_step=1e-5)
    calls = [0]
    make = integ._make_rk4

    def counting_make(F_, Omega_):
        step = make(F_, Omega_)

        def counted(y, h, k=None):
            calls[0] += 1
            return step(y, h, k)

        def strides(y, h, k, n):  # the substeps without event, in one call
            done, y, k = step.strides(y, h, k, n)
            calls[0] += done + (done < n)  # their RK4 steps, and the one that met an event
            return done, y, k
        counted.holds, counted.report, counted.strides = step.holds, step.report, strides
        return counted

    integ._make_rk4 = counting_make
    integ.set_initial([0.0] * 14)
    for _ in range(int(round(T / dt))):
        integ.advance(dt, F, rpm * RPM)
    return calls[0], integ


@pytest.mark.parametrize("F, rpm", [(1500.0, 15.0), (800.0, -3.0)])
def test_events_are_located_superlinearly(F, rpm):
    """Illinois regula falsi locates a stick/slip switch to EVENT_TIME_TOL = 1e-12 s within a
    1e-5 s substep in about 9 re-integrations; plain bisection needs ~23, one-sided regula
    falsi more. A locator that still converges, only slower, is caught here."""
    calls, integ = counted_run(DEFAULT, F, rpm)
    assert integ.n_events >= 4
    per_event = (calls - integ.n_substeps) / integ.n_events
    assert 2 <= per_event <= 14, per_event


# --------------------------------------------------------------------------- advance bookkeeping

@pytest.mark.parametrize("dt", [0.0, -1e-4, math.nan, math.inf])
def test_advance_refuses_a_step_that_is_not_finite_and_positive(dt):
    integ = stepper.StickSlipIntegrator(DEFAULT)
    with pytest.raises(stepper.IntegrationError, match="communication step"):
        integ.advance(dt, 500.0, 50 * RPM)
    assert integ.t == 0.0 and integ.n_substeps == 0


def test_advance_keeps_time_and_notices_a_new_max_step():
    integ = stepper.StickSlipIntegrator(DEFAULT, max_step=1e-4)
    integ.set_initial([0.0] * 14, t=0.5)
    for _ in range(3):
        integ.advance(1e-3, 0.0, 50 * RPM)
    assert integ.t == pytest.approx(0.503, abs=1e-15)
    assert integ.n_substeps == 30
    integ.max_step = 2.5e-4  # a changed setting: the cached plan for dt = 1e-3 must not be used
    integ.advance(1e-3, 0.0, 50 * RPM)
    assert integ.n_substeps == 34


def test_a_non_finite_state_is_reported():
    integ = stepper.StickSlipIntegrator(DEFAULT)
    integ.set_initial([0.0] * 13 + [math.nan])
    with pytest.raises(stepper.IntegrationError, match="non-finite"):
        integ.advance(1e-4, 500.0, 50 * RPM)


# --------------------------------------------------------------------------- equilibrium corners

def test_equilibrium_at_zero_speed_carries_no_friction_load():
    """Omega = 0: no sliding equilibrium; eq. 9 returns the unloaded static state (springs
    in y relaxed), the x-motion still clamped."""
    for p in (DEFAULT, ASYM):
        z = physics.equilibrium(900.0, 0.0, p)
        assert z[:3] == [0.0, 0.0, 0.0]
        assert z[3:7] == pytest.approx(physics.x_static(900.0, p), rel=1e-15)
    # any other speed, however slow, carries the friction load (1 rad/s included)
    for Omega in (1e-6, 1.0, -1.0):
        z = physics.equilibrium(900.0, Omega, ASYM)
        Ff0 = physics.friction_force(900.0, Omega, 0.0, ASYM)
        assert z[2] == pytest.approx(2 * Ff0 / ASYM.k6, rel=1e-12)
        assert z[0] == z[1] == pytest.approx(z[2] + Ff0 / ASYM.k2, rel=1e-12)


@pytest.mark.parametrize("k2, k6", [(0.8, 0.5), (7.5e5, 0.9)])
def test_equilibrium_with_soft_supports_is_a_rest_point(k2, k6):
    """Stiffnesses below 1 N/m are valid: eq. 9 still balances the friction load."""
    p = ASYM.with_values(k2=k2, k6=k6)
    z = physics.equilibrium(300.0, 80 * RPM, p)
    dz = physics.rhs(z, 300.0, 80 * RPM, p)
    assert max(abs(v) for v in dz) < 1e-9 * 300.0 / p.m1
    assert z[2] > 0 and z[0] > z[2]


@pytest.mark.parametrize("name", ["k2", "k6"])
def test_equilibrium_without_a_tangential_spring_is_finite(name):
    """k2 = 0 or k6 = 0 (allowed, >= 0): nothing holds the friction load statically; eq. 9
    returns finite values (0 for the undetermined displacements) instead of dividing by 0."""
    p = DEFAULT.with_values(**{name: 0.0}).validated()
    z = physics.equilibrium(500.0, 50 * RPM, p)
    assert all(math.isfinite(v) for v in z)
    if name == "k6":
        assert z[2] == 0.0
    else:
        assert z[0] == z[1] == 0.0 and z[2] > 0


# --------------------------------------------------------------------------- modes at new inputs

def set_y(integ, i, value):
    """Set tangential state i of the integrator (its state is an immutable tuple)."""
    integ.y = integ.y[:i] + (value,) + integ.y[i + 1:]


def stuck_start(F=500.0, load_factor=0.6, u2_factor=0.5):
    """Lining 1 stuck to the disc with a spring load load_factor * F mu_s, lining 2 sliding."""
    p = ASYM.with_values(R_E=0.125)  # V / R_E == Omega exactly
    Omega = 16 * RPM
    V = Omega * p.R_E
    load = load_factor * F * physics.static_mu(p)
    integ = stepper.StickSlipIntegrator(p)
    integ.set_initial([load / p.k2, 0.0, 0.0, 0, 0, 0, 0, V, u2_factor * V, V, 0, 0, 0, 0])
    integ.refresh_modes(F, Omega)
    assert integ.modes == [stepper.STICK, 1 if u2_factor < 1 else -1]
    return integ, p, F, Omega, V


def test_a_stuck_lining_stays_stuck_while_the_load_is_within_the_limit():
    integ, p, F, Omega, V = stuck_start()
    set_y(integ, 3, V * (1 + 1e-14))  # rounding off the disc speed is snapped back
    integ.refresh_modes(0.7 * F, Omega)  # load 0.6 / 0.7 of the limit
    assert integ.modes[0] == stepper.STICK and integ.y[3] == V
    integ.advance(1e-4, 0.7 * F, Omega)
    assert integ.state()[7] == V


def test_a_stuck_outer_lining_stays_stuck_while_the_load_is_within_the_limit():
    """The same for lining 2 (its speed is y[4]). Slip: the stick test of lining i reading
    y[3 - i] (lining 2 then compared the caliper's position with the disc speed and slid)."""
    p = ASYM.with_values(R_E=0.125)  # V / R_E == Omega exactly
    F, Omega = 500.0, 16 * RPM
    V = Omega * p.R_E
    load = 0.6 * F * physics.static_mu(p)
    integ = stepper.StickSlipIntegrator(p)
    integ.set_initial([0.0, load / p.k2, 0.0, 0, 0, 0, 0, 0.5 * V, V, V, 0, 0, 0, 0])
    integ.refresh_modes(F, Omega)  # sliding at v_rel == 0 within the limit: sticks
    assert integ.modes == [1, stepper.STICK]
    set_y(integ, 4, V * (1 + 1e-14))  # rounding off the disc speed is snapped back
    integ.refresh_modes(0.7 * F, Omega)
    assert integ.modes == [1, stepper.STICK] and integ.y[4] == V


@pytest.mark.parametrize("F", [500.0, 1.0])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_a_stuck_lining_breaks_loose_when_the_clamp_force_drops(sign, F):
    integ, p, F, Omega, V = stuck_start(F)
    set_y(integ, 0, sign * integ.y[0])
    integ.refresh_modes(0.5 * F, Omega)  # load 0.6 / 0.5 of the limit
    assert integ.modes[0] == (1 if sign > 0 else -1)  # slides the way its spring pulls it


@pytest.mark.parametrize("factor, mode", [(1.2, 1), (0.8, -1)])
def test_a_stuck_lining_slides_when_the_disc_speed_changes(factor, mode):
    integ, p, F, Omega, V = stuck_start()
    integ.refresh_modes(F, factor * Omega)
    assert integ.modes[0] == mode  # the disc outruns it (+1) or it outruns the disc (-1)


def test_modes_follow_the_slip_without_clamp_force():
    integ, p, F, Omega, V = stuck_start(u2_factor=1.5)
    integ.refresh_modes(0.0, Omega)
    assert integ.modes == [1, -1]  # lining 1 at v_rel == 0 counts as +1, lining 2 is faster
    integ.refresh_modes(0.0, -Omega)
    assert integ.modes == [-1, -1]


def test_a_sliding_lining_follows_a_reversed_disc():
    integ, p, F, Omega, V = stuck_start()
    integ.refresh_modes(F, -Omega)
    assert integ.modes == [-1, -1]
    integ.refresh_modes(F, Omega)  # and back: lining 2 (half the surface speed) slides at +1
    assert integ.modes[1] == 1


def test_without_clamp_force_both_linings_follow_their_slip():
    integ, p, F, Omega, V = stuck_start()  # lining 2 at half the surface speed: mode +1
    integ.refresh_modes(0.0, -Omega)
    assert integ.modes == [-1, -1]


def test_no_events_without_clamp_force():
    """F = 0: a lining crossing the disc surface speed is no event (there is no friction)."""
    p = DEFAULT
    integ = stepper.StickSlipIntegrator(p)
    V = 30 * RPM * p.R_E
    integ.set_initial([0.0] * 7 + [0.2 * V, 1.8 * V, 0.0] + [0.0] * 4)
    integ.advance(1e-3, 0.0, 30 * RPM)
    assert integ.n_events == 0 and integ.n_substeps == 10


@pytest.mark.parametrize("F", [500.0, 1.0])
@pytest.mark.parametrize("load_factor, mode", [(1.5, 1), (-1.5, -1), (0.5, stepper.STICK)])
def test_a_sliding_lining_at_the_disc_speed_sticks_or_slides_on(load_factor, mode, F):
    """Sliding (mode -1) with v_rel exactly 0 at a step start: it sticks if its load is within
    F mu_s, else slides the way the load pulls."""
    integ, p, F, Omega, V = stuck_start(F)
    integ.modes = [-1, 1]
    set_y(integ, 0, load_factor * F * physics.static_mu(p) / p.k2)
    integ.refresh_modes(F, Omega)
    assert integ.modes[0] == mode


# --------------------------------------------------------------------------- settings

@pytest.mark.parametrize("max_step", [0.0, -1e-4, math.nan, math.inf, 0.5 * stepper.MIN_MAX_STEP])
def test_max_step_out_of_range_is_refused(max_step):
    with pytest.raises(ValueError, match="max_step"):
        stepper.StickSlipIntegrator(DEFAULT, max_step=max_step)


def test_the_shortest_max_step_is_accepted():
    integ = stepper.StickSlipIntegrator(DEFAULT, max_step=stepper.MIN_MAX_STEP)
    assert integ.max_step == stepper.MIN_MAX_STEP and integ.modes == [1, 1] and integ.t == 0.0
    assert integ.state() == [0.0] * 14  # a new integrator is at rest
    integ.t = 3.0
    integ.set_initial([1e-6] * 14)  # a new initial state starts at t = 0 unless told otherwise
    assert integ.t == 0.0 and integ.state() == [1e-6] * 14


def test_rk4_step_limit_without_tangential_springs():
    """No y-stiffness: no oscillation to resolve, no limit; very soft springs: a long one."""
    free = DEFAULT.with_values(k2=0.0, k6=0.0)
    assert stepper.rk4_step_limit(free) == math.inf
    stepper.StickSlipIntegrator(free, max_step=1e-3)
    soft = DEFAULT.with_values(k2=0.1, k6=0.1)
    assert 1.0 < stepper.rk4_step_limit(soft) < math.inf


@pytest.mark.parametrize("p", [DEFAULT, ASYM, DEFAULT.with_values(k2=3e6, m2=0.2, k6=4e6)])
def test_rk4_step_limit_is_conservative_but_not_far_off(p):
    """2 / omega_max with a Gershgorin bound of the y-block's highest natural frequency:
    below RK4's 2.83 / omega_max, within a factor 2 of 2 / omega_max."""
    M, _, K = physics.mass_damping_stiffness(0.0, 1.0, p)
    w_max = math.sqrt(max(np.linalg.eigvals(np.diag([1 / m for m in M[:3]]) @ np.array(K)[:3, :3]).real))
    limit = stepper.rk4_step_limit(p)
    assert 1.0 / w_max <= limit <= 2.0 / w_max


def test_releasing_the_brake_frees_a_stuck_lining_even_without_spring_load():
    """F -> 0: nothing holds a lining to the disc, even one whose springs carry no load."""
    integ, p, F, Omega, V = stuck_start(load_factor=0.0)
    integ.refresh_modes(0.0, Omega)
    assert integ.modes[0] == 1
    integ.advance(1e-3, 0.0, Omega)
    assert integ.state()[7] != V  # it no longer moves with the disc (the caliper pulls it)


# --------------------------------------------------------------------------- state and small helpers

def test_get_state_set_state_replays_bit_identically():
    """The FMU's state save/restore: a run resumed from a saved state (stick/slip events and
    counters included) continues exactly as the uninterrupted one."""
    a = stepper.StickSlipIntegrator(ASYM, max_step=1e-5)
    a.set_initial([0.0] * 14)
    for _ in range(60):  # to a moment at which a lining sticks
        a.advance(1e-3, 1500.0, 15 * RPM)
        if stepper.STICK in a.modes and a.t > 0.01:
            break
    then = (a.t, list(a.y), list(a.x), list(a.modes), a.n_substeps, a.n_events)
    saved = a.get_state()
    assert a.n_events > 0 and stepper.STICK in a.modes
    for _ in range(10):
        a.advance(1e-3, 1500.0, 15 * RPM)
    b = stepper.StickSlipIntegrator(ASYM, max_step=1e-5)
    b.set_state(saved)
    assert (b.t, list(b.y), list(b.x), b.modes, b.n_substeps, b.n_events) == then
    assert b.get_state() == saved
    for _ in range(10):
        b.advance(1e-3, 1500.0, 15 * RPM)
    assert b.get_state() == a.get_state()
    assert b.outputs(1500.0, 15 * RPM) == a.outputs(1500.0, 15 * RPM)


def test_clamp_force_brake_torque_and_parameter_dict():
    p = ASYM
    assert physics.clamp_force(1.5e6, p) == pytest.approx(1.5e6 * p.A_piston, rel=1e-15)
    assert physics.clamp_force(-2e5, p) == 0.0  # a negative line pressure releases the brake
    assert physics.brake_torque(120.0, 80.0, p) == pytest.approx(200.0 * p.R_E, rel=1e-15)
    assert physics.brake_torque(-120.0, -80.0, p) < 0  # reverse rotation
    d = p.as_dict()
    assert d["m2"] == 0.42 and d["delta"] == 1.4 and physics.Parameters(**d) == p


def test_friction_law_at_zero_slip():
    """v_rel == 0 exactly: eq. 7 gives no friction force (sticking is the integrator's call)."""
    p = ASYM.with_values(R_E=0.125)
    Omega = 16 * RPM
    assert physics.friction_force(700.0, Omega, Omega * p.R_E, p) == 0.0
    assert physics.friction_force(700.0, Omega, 0.999 * Omega * p.R_E, p) > 0


@pytest.mark.parametrize("delta, expected", [(1.5, 0.0), (2.5, 0.0), (0.5, math.inf)])
def test_negative_damping_at_zero_speed(delta, expected):
    """The slope of s**delta at s = 0: 0 for delta > 1, unbounded for delta < 1; the limit of
    the slope at small speeds agrees."""
    p = DEFAULT.with_values(delta=delta)
    assert physics.negative_damping(800.0, 0.0, p) == expected
    small = physics.negative_damping(800.0, 1e-9 * p.omega_s, p)
    # n(s) ~ s**(delta - 1): 1.7e-3 N.s/m at s = 1e-9 for delta = 1.5, 5.7e5 for delta = 0.5
    assert (small < 1e-2) if expected == 0.0 else (small > 1e5)


def test_a_light_clamp_force_at_zero_speed_is_stuck_too():
    """Any F > 0 at Omega = 0 holds the linings (0.5 N as well as 500 N): the stuck system."""
    assert live.is_stuck(0.5, 0.0) and not live.is_stuck(0.0, 0.0) and not live.is_stuck(0.5, 1e-9)
    n, g, f = live.live_outputs(0.5, 0.0, DEFAULT)
    assert live.live_outputs(500.0, 0.0, DEFAULT) == pytest.approx((n, g, f), rel=1e-9)  # F only enters x
    assert len(live.eigenvalues(0.5, 0.0, DEFAULT)) == 10


# --------------------------------------------------------------------------- reused work (fast paths)

@pytest.fixture(autouse=True)
def cold_rk4_factories():
    """Each test here generates the RK4 closures it steps with (stepper._RK4_FACTORIES is a
    module-wide cache: otherwise only the first test that needs a mode pattern generates it,
    and mutmut, which maps tests to the functions they call, would test the generator's
    mutants with those few tests alone; see docs/mutation.md)."""
    stepper._RK4_FACTORIES.clear()


@pytest.mark.parametrize("modes", [(1, -1), (-1, 1), (0, 1)])
def test_output_row_with_a_quadratic_stribeck_exponent(modes):
    """delta = 2 (a Gaussian Stribeck curve): the rows are eq. 1 with mu = mu_c + Delta mu
    exp(-(v_rel / omega_s)^2). Slip: the closed form of delta = 1, A + B exp(g u + z), chosen
    for another delta (`p.delta == 2.0`)."""
    p = ASYM.with_values(delta=2.0, R_E=0.125)  # V / R_E == Omega exactly
    F, Omega = 700.0, 30 * RPM
    V = Omega * p.R_E
    u = [V if s == 0 else V * (1.0 - 0.4 * s) for s in modes]  # v_rel of sign s: sliding s
    y1 = 0.3 * F * physics.static_mu(p) / p.k2 if modes[0] == 0 else 2e-6
    z = [y1, -1e-6, 5e-7, 0, 0, 0, 0, u[0], u[1], 1e-3, 0, 0, 0, 0]
    integ = stepper.StickSlipIntegrator(p)
    integ.set_initial(z)
    row = dict(zip(stepper.OUTPUT_NAMES, integ.outputs(F, Omega)))
    assert tuple(integ.modes) == modes
    Ff = [p.c2 * (u[i] - z[9]) + p.k2 * (z[i] - z[2]) if modes[i] == 0
          else physics.friction_force(F, Omega, u[i], p) for i in (0, 1)]
    ay = physics.y_accelerations(z[0], z[1], z[2], u[0], u[1], z[9], *Ff, p)
    assert [row["Ff1"], row["Ff2"]] == pytest.approx(Ff, rel=1e-12)
    for i, name in ((0, "a_y1"), (1, "a_y2")):
        assert row[name] == (0.0 if modes[i] == 0 else pytest.approx(ay[i], rel=1e-10))
    assert row["a_yc"] == pytest.approx(ay[2], rel=1e-10)


def fresh_copy(integ):
    """A new integrator restored from integ's state: it has computed nothing yet."""
    b = stepper.StickSlipIntegrator(integ.p, max_step=integ.max_step)
    b.set_state(integ.get_state())
    return b


CHANGES = ["clamp force", "disc speed", "lining speed set", "caliper moved", "none"]


@pytest.mark.parametrize("change", CHANGES)
@pytest.mark.parametrize("drive", ["advance, outputs", "advance_outputs", "outputs first"])
def test_reused_work_belongs_to_its_state_and_inputs(change, drive):
    """What the stepper reuses (the report of a state as the next step's first RK4 stage,
    the mode refresh skipped after steps that ended strictly inside their modes, the step's
    x accelerations in the output row, the fused step of advance_outputs) belongs to one
    state and one set of inputs: after the inputs change or the state is set from outside,
    a running integrator computes, bit for bit, what a fresh one restored from its state
    computes. Slips: the report reused for another state or step function, the settled check
    joined by `and` or reading the wrong field, outputs() keeping the modes and x
    accelerations of the last step's inputs."""
    a, p, F, Omega, V = stuck_start()  # lining 1 stuck at 0.6 of its limit, lining 2 sliding
    dt = 1e-4
    for _ in range(6):  # lining 2 sticks too; settled steps (advance_outputs: fused ones)
        if drive == "advance_outputs":
            a.advance_outputs(dt, F, Omega)
        else:
            a.advance(dt, F, Omega)
            a.outputs(F, Omega)
    assert a._settled is not None and a.modes == [stepper.STICK, stepper.STICK]  # the premise
    F2, W2 = {"clamp force": (0.5 * F, Omega), "disc speed": (F, 1.2 * Omega)}.get(change, (F, Omega))
    if change == "lining speed set":  # off the disc speed: it slides
        set_y(a, 3, 0.9 * V)
    elif change == "caliper moved":  # the stick forces change, within the limit: same modes
        set_y(a, 2, a.y[2] + 0.05 * F * physics.static_mu(p) / p.k2)
    b = fresh_copy(a)
    n_events = a.n_events
    if drive == "outputs first" and change != "lining speed set":
        # the row at the new inputs before any step with them (outputs() at the last step's
        # inputs keeps its modes: a speed set from outside is looked at by the next step)
        assert a.outputs(F2, W2) == b.outputs(F2, W2)
    slid = False
    for _ in range(4):
        if drive == "advance_outputs":
            row_a = a.advance_outputs(dt, F2, W2)
        else:
            a.advance(dt, F2, W2)
            row_a = a.outputs(F2, W2)
        b.advance(dt, F2, W2)
        assert row_a == b.outputs(F2, W2)
        assert a.get_state() == b.get_state()
        slid |= a.modes[0] != stepper.STICK or a.n_events > n_events  # (or slid and stuck again)
    assert slid == (change in ("clamp force", "disc speed", "lining speed set"))


def test_fused_steps_are_taken_only_for_the_step_they_were_made_for():
    """advance_outputs against advance() + outputs(), bit for bit, from rest at the paper's
    brake (stick/slip events at constant inputs): one substep per step (fused steps meeting
    events), steps of two substeps repeated, a finer max_step, a step a few ulp longer.
    Slips: a fused step made for a step of several substeps (it would step the tangential
    motion by one substep only), taken for another dt or max_step, or a refused fused step
    (an event) not handed to advance()."""
    a, b = stepper.StickSlipIntegrator(DEFAULT), stepper.StickSlipIntegrator(DEFAULT)
    for integ in (a, b):
        integ.set_initial([0.0] * 14)
    F, Omega, h = 1500.0, 15 * RPM, a.max_step
    fused = 0
    for k in range(400):
        dt = 2 * h if 100 <= k < 150 else (h * (1 + 4e-16) if k % 40 == 39 else h)
        if k == 250:
            for integ in (a, b):
                integ.max_step = 0.5 * h
        fused += a._fast is not None and a._fast[0] == dt
        row = a.advance_outputs(dt, F, Omega)
        b.advance(dt, F, Omega)
        assert row == b.outputs(F, Omega)
        assert a.get_state() == b.get_state()
    assert fused >= 150 and a.n_events >= 4  # the premise: fused steps, and events among them


def test_a_non_finite_state_in_a_fused_step_is_reported():
    """Slip: the fused step's finiteness check returning something else than None (it must
    hand the step to advance(), which reports it)."""
    integ = stepper.StickSlipIntegrator(DEFAULT)
    integ.set_initial([0.0] * 14)
    for _ in range(3):
        integ.advance_outputs(1e-4, 500.0, 50 * RPM)
    assert integ._fast is not None  # the next step is fused
    integ.x = (1e308,) * 8
    with pytest.raises(stepper.IntegrationError, match="non-finite"):
        integ.advance_outputs(1e-4, 500.0, 50 * RPM)
