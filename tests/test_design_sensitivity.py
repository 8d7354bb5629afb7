"""Fast, FMU-free tests of harness.analysis.sensitivity (issue 23 s.7: the design suite under
mutmut).

Every analytic derivative is checked against central differences of the quantity it is the
derivative of (the friction slope physics.negative_damping, the Jacobian physics.jacobian, an
eigenvalue of a perturbed matrix, the critical force and speed of harness.analysis.boundary),
the eigenvectors against A v = lambda v and w^H A = lambda w^H, and the ranking against |value|.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from discbrake7dof import physics
from discbrake7dof.physics import DEFAULT, RPM
from harness.analysis import boundary, linear
from harness.analysis import sensitivity as S
from harness.errors import UsageError

H = 1e-5  # step in ln x of the central differences

#: asymmetric brakes (m1 != m2) with delta below, at and above 1
BRAKE_LO = DEFAULT.with_values(m1=0.30, m2=0.42, delta=0.8, k2=DEFAULT.k2 * 1.15).validated()
BRAKE_HI = DEFAULT.with_values(m1=0.33, m2=0.45, delta=1.35, c6=DEFAULT.c6 * 0.8).validated()
BRAKE_ONE = DEFAULT.with_values(m2=0.42).validated()


def scaled(p, name, factor):
    return p.with_values(**{name: getattr(p, name) * factor})


def d_ln(f, p, name):
    """d f / d ln p_name by central differences."""
    return (f(scaled(p, name, math.exp(H))) - f(scaled(p, name, math.exp(-H)))) / (2 * H)


# --------------------------------------------------------------------------- friction slope

@pytest.mark.parametrize("p", [BRAKE_LO, BRAKE_ONE, BRAKE_HI], ids=["d<1", "d=1", "d>1"])
@pytest.mark.parametrize("rpm", [12.0, 180.0])  # s = Omega/omega_s below and above 1
def test_friction_slope_derivative_is_the_log_derivative_of_the_slope(p, rpm):
    F, Om = 800.0, rpm * RPM
    n = lambda q, F=F, Om=Om: physics.negative_damping(F, Om, q)  # noqa: E731
    for name in S._FRICTION:
        assert S.friction_slope_derivative(F, Om, p, name) == pytest.approx(
            d_ln(n, p, name), rel=1e-6), name
    fd_F = (n(p, F * math.exp(H)) - n(p, F * math.exp(-H))) / (2 * H)
    fd_O = (n(p, F, Om * math.exp(H)) - n(p, F, Om * math.exp(-H))) / (2 * H)
    assert S.friction_slope_derivative(F, Om, p, S.LOAD) == pytest.approx(fd_F, rel=1e-6)
    assert S.friction_slope_derivative(F, Om, p, S.SPEED) == pytest.approx(fd_O, rel=1e-6)
    assert abs(fd_O) > 1e-3 * abs(n(p))  # not a test of zeros


def test_friction_slope_derivative_refuses_what_it_cannot_differentiate():
    with pytest.raises(ValueError, match="'k2' does not enter the friction slope"):
        S.friction_slope_derivative(800.0, 5.0, DEFAULT, "k2")
    # at zero slip only the factors of n are defined
    p = BRAKE_HI
    n0 = physics.negative_damping(800.0, 0.0, p)
    assert S.friction_slope_derivative(800.0, 0.0, p, "delta_mu") == n0
    assert S.friction_slope_derivative(800.0, 0.0, p, "F") == n0
    assert S.friction_slope_derivative(800.0, 0.0, p, "R_E") == -n0
    for name in ("omega_s", "delta", "Omega"):
        with pytest.raises(UsageError, match=r"need a disc speed > 0 \(at 0 the sliding"):
            S.friction_slope_derivative(800.0, 0.0, p, name)


# --------------------------------------------------------------------------- dA / d ln p

@pytest.mark.parametrize("p", [BRAKE_LO, BRAKE_HI], ids=["d<1", "d>1"])
def test_jacobian_derivative_against_central_differences_of_the_jacobian(p):
    F, Om = 650.0, 35.0 * RPM
    jac = lambda q, F=F, Om=Om: np.array(physics.jacobian(F, Om, q))  # noqa: E731
    for name in S.NAMES:
        an = S.jacobian_derivative(F, Om, p, name)
        fd = d_ln(jac, p, name)
        assert an.shape == (14, 14)
        assert np.allclose(an, fd, rtol=1e-6, atol=1e-7 * max(1.0, np.abs(fd).max())), name
        if name in ("mu_c", "A_piston"):
            assert np.all(an == 0.0)
        else:
            assert np.abs(an).max() > 0, name
    for name, f in ((S.LOAD, lambda x: jac(p, F * x)), (S.SPEED, lambda x: jac(p, F, Om * x))):
        fd = (f(math.exp(H)) - f(math.exp(-H))) / (2 * H)
        assert np.allclose(S.jacobian_derivative(F, Om, p, name), fd, rtol=1e-6, atol=1e-9), name


def test_state_matrix_is_the_jacobian_s_structure():
    F, Om = 650.0, 35.0 * RPM
    M, C, K = physics.mass_damping_stiffness(F, Om, BRAKE_HI)
    A = S._state_matrix(M, C, K)
    assert np.allclose(A, np.array(physics.jacobian(F, Om, BRAKE_HI)), rtol=1e-12, atol=1e-12)


def test_jacobian_derivative_refuses_an_unknown_name():
    with pytest.raises(UsageError) as e:
        S.jacobian_derivative(650.0, 3.0, DEFAULT, "k7")
    assert str(e.value) == f"unknown parameter 'k7': one of {', '.join(S.NAMES)}"


# --------------------------------------------------------------------------- d lambda

def _matrix_system(A):
    import scipy.linalg

    lam, W, V = scipy.linalg.eig(A, left=True, right=True)
    order = np.lexsort((-lam.imag, -lam.real))
    return S.EigenSystem(lam[order], W[:, order], V[:, order])


def test_eigenvalue_derivative_is_the_first_order_change_of_the_eigenvalue():
    """A generic nonsymmetric matrix (complex eigenvalues, left != right vectors): d lambda
    = w^H dA v / (w^H v) against the eigenvalues of A + h dA."""
    rng = np.random.default_rng(6)  # eigenvalues at least 1.2 apart: well conditioned
    A = rng.normal(size=(6, 6))
    dA = rng.normal(size=(6, 6))
    es = _matrix_system(A)
    h = 1e-6
    lp = np.linalg.eigvals(A + h * dA)
    lm = np.linalg.eigvals(A - h * dA)
    assert np.any(es.eigenvalues.imag != 0)
    for k, lam in enumerate(es.eigenvalues):
        fd = (lp[np.argmin(abs(lp - lam))] - lm[np.argmin(abs(lm - lam))]) / (2 * h)
        d = S.eigenvalue_derivative(es, k, dA)
        assert type(d) is complex
        assert abs(d - fd) <= 1e-6 * max(1.0, abs(fd)), k


@pytest.mark.parametrize("p", [BRAKE_LO, BRAKE_HI], ids=["d<1", "d>1"])
def test_eigensystem_has_left_and_right_eigenvectors_least_stable_first(p):
    F, rpm = 900.0, 40.0
    A = np.array(physics.jacobian(F, rpm * RPM, p))
    es = S.eigensystem(F, rpm, p)
    lam = es.eigenvalues
    assert lam.shape == (14,)
    scale = np.linalg.norm(A, 2)
    for k in range(14):
        v, w = es.right[:, k], es.left[:, k]
        assert np.linalg.norm(A @ v - lam[k] * v) <= 1e-9 * scale
        assert np.linalg.norm(np.conj(w) @ A - lam[k] * np.conj(w)) <= 1e-9 * scale
    assert np.all(np.diff(lam.real) <= 0)
    for k in range(13):  # of a conjugate pair, Im > 0 first
        if lam[k].real == lam[k + 1].real:
            assert lam[k].imag > lam[k + 1].imag


def test_level_index_is_the_level_th_largest_real_part():
    es = S.EigenSystem(np.array([1.0 + 2j, 1.0 - 2j, -0.5 + 1j, -0.5 - 1j, -3.0]),
                       np.eye(5), np.eye(5))
    assert [S._level_index(es, k) for k in (1, 2, 3, 4, 5)] == [0, 1, 2, 3, 4]
    es = S.EigenSystem(np.array([-3.0, -0.5 + 1j, 2.0, -0.5 - 1j]), np.eye(4), np.eye(4))
    assert [S._level_index(es, k) for k in (1, 2, 3, 4)] == [2, 1, 3, 0]


def test_real_part_derivatives_of_the_least_stable_and_of_a_level():
    """d Re lambda/d ln x of the least stable eigenvalue (default), of the level-th largest real
    part, and of a chosen one; with_operating adds F and Omega."""
    p, F, rpm = BRAKE_HI, 900.0, 40.0
    re = lambda q, F=F, rpm=rpm: np.sort(  # noqa: E731
        np.linalg.eigvals(np.array(physics.jacobian(F, rpm * RPM, q))).real)[::-1]
    names = ("k2", "c6", "m2", "delta_mu", "omega_s")
    d0 = S.real_part_derivatives(F, rpm, p, names=names)
    assert list(d0) == list(names)
    d3 = S.real_part_derivatives(F, rpm, p, level=3, names=names, with_operating=True)
    assert list(d3) == list(names) + ["F", "Omega"]
    gaps = np.diff(re(p))
    assert -gaps[1] > 1e-3 and -gaps[3] > 1e-3  # the pairs of levels 1-2 and 3-4 are apart
    for n in names:
        assert d0[n] == pytest.approx(d_ln(lambda q: re(q)[0], p, n), rel=1e-5, abs=1e-7), n
        assert d3[n] == pytest.approx(d_ln(lambda q: re(q)[2], p, n), rel=1e-5, abs=1e-7), n
    fd_F = (re(p, F * math.exp(H))[2] - re(p, F * math.exp(-H))[2]) / (2 * H)
    fd_O = (re(p, F, rpm * math.exp(H))[2] - re(p, F, rpm * math.exp(-H))[2]) / (2 * H)
    assert d3["F"] == pytest.approx(fd_F, rel=1e-5, abs=1e-7)
    assert d3["Omega"] == pytest.approx(fd_O, rel=1e-5, abs=1e-7)
    # eigenvalue k = 3 given directly: that eigenvalue (here the 4th largest real part)
    es = S.eigensystem(F, rpm, p)
    d_k = S.real_part_derivatives(F, rpm, p, k=3, names=names)
    assert d_k["k2"] == pytest.approx(d_ln(lambda q: re(q)[3], p, "k2"), rel=1e-5, abs=1e-7)
    assert es.eigenvalues[3].real == pytest.approx(re(p)[3])


# --------------------------------------------------------------------------- critical values

def test_critical_force_elasticities_against_central_differences():
    p, rpm = BRAKE_LO, 60.0
    fc = boundary.critical_force(rpm, level=2, p=p)
    assert 0 < fc < math.inf
    e = S.critical_force_elasticities(rpm, p)
    assert set(e) == set(S.NAMES)
    assert S.critical_force_elasticities(rpm, p, F_crit=fc) == pytest.approx(e, rel=1e-9)
    for name in ("k2", "c6", "m1", "delta_mu", "omega_s", "delta", "R_E", "mu_c"):
        fd = d_ln(lambda q: math.log(boundary.critical_force(rpm, level=2, p=q)), p, name)
        assert e[name] == pytest.approx(fd, rel=1e-5, abs=1e-7), name
    assert e["mu_c"] == 0.0 and abs(e["delta_mu"]) > 0.1
    # level 4: the next boundary, its own crossing eigenvalue
    e4 = S.critical_force_elasticities(rpm, p, level=4)
    fd4 = d_ln(lambda q: math.log(boundary.critical_force(rpm, level=4, p=q)), p, "k2")
    assert boundary.critical_force(rpm, level=4, p=p) < math.inf
    assert e4["k2"] == pytest.approx(fd4, rel=1e-5, abs=1e-7) and e4["k2"] != pytest.approx(e["k2"])


def test_no_elasticity_where_the_critical_value_is_zero_or_infinite():
    for fc in (0.0, math.inf):
        e = S.critical_force_elasticities(60.0, DEFAULT, F_crit=fc)
        assert list(e) == list(S.NAMES) and all(math.isnan(x) for x in e.values())
    for vc in (0.0, math.inf, math.nan):
        e = S.critical_speed_elasticities(800.0, DEFAULT, rpm_crit=vc)
        assert list(e) == list(S.NAMES) and all(math.isnan(x) for x in e.values())


def test_critical_speed_elasticities_against_central_differences_and_with_a_pressure():
    """delta = 1 (the critical speed is a root below which the brake is unstable)."""
    p = BRAKE_ONE
    F = 1.3 * boundary.critical_force(60.0, level=2, p=p)
    vc = boundary.critical_speed(F, level=2, p=p)
    assert S.critical_speed(F, p) == vc and 60.0 < vc < boundary.RPM_MAX
    e = S.critical_speed_elasticities(F, p)
    assert S.critical_speed_elasticities(F, p, rpm_crit=vc) == pytest.approx(e, rel=1e-9)
    for name in ("k2", "c6", "m2", "delta_mu", "omega_s", "R_E"):
        fd = d_ln(lambda q: math.log(boundary.critical_speed(F, level=2, p=q)), p, name)
        assert e[name] == pytest.approx(fd, rel=1e-5, abs=1e-7), name
    assert e["A_piston"] == 0.0
    # the load a line pressure P: F = P A_piston moves with the piston area
    P = F / p.A_piston
    ep = S.critical_speed_elasticities(F, p, pressure_held=True)
    fd = d_ln(lambda q: math.log(boundary.critical_speed(P * q.A_piston, level=2, p=q)), p, "A_piston")
    assert ep["A_piston"] == pytest.approx(fd, rel=1e-5) and abs(fd) > 0.1
    assert ep["k2"] == e["k2"]


def test_critical_speed_is_nan_below_delta_one_and_boundary_s_otherwise():
    assert math.isnan(S.critical_speed(900.0, BRAKE_LO))
    F = 1.3 * boundary.critical_force(60.0, level=2, p=BRAKE_ONE)
    assert S.critical_speed(F, BRAKE_ONE) == boundary.critical_speed(F, level=2, p=BRAKE_ONE)
    assert S.critical_speed(F, BRAKE_ONE, level=4) == boundary.critical_speed(F, level=4, p=BRAKE_ONE)
    # delta exactly 1 is not "below 1"
    assert math.isfinite(S.critical_speed(F, BRAKE_ONE))


# --------------------------------------------------------------------------- the point

def test_at_point_against_the_spectrum_and_central_differences():
    p, F, rpm = BRAKE_ONE, 900.0, 40.0
    s = S.at_point(F, rpm, p)
    sp = linear.spectrum(F, rpm, p)
    assert (s.F, s.rpm, s.held) == (900.0, 40.0, "force") and s.parameters is p
    assert s.growth_rate == pytest.approx(sp.growth_rate, abs=1e-9)
    assert s.frequency == pytest.approx(sp.frequency, rel=1e-9)  # Hz
    top = S.eigensystem(F, rpm, p).eigenvalues[0]
    assert s.frequency == pytest.approx(abs(top.imag) / (2 * math.pi), rel=1e-12) and s.frequency > 10
    # the sensitivity's critical values come from the boundary's fast path: equal to brentq's to
    # its tolerance (harness.analysis.boundary.SlopeFamily)
    assert s.critical_force == pytest.approx(boundary.critical_force(rpm, level=2, p=p), rel=1e-10)
    assert s.critical_speed == pytest.approx(boundary.critical_speed(F, level=2, p=p), rel=1e-10)
    assert set(s.derivatives) == set(S.NAMES)
    for name in ("k2", "c6", "m1", "m2", "delta_mu", "omega_s", "R_E"):
        g = d_ln(lambda q: linear.growth_rate(F, rpm, q), p, name)
        assert s.derivatives[name] == pytest.approx(g, rel=1e-5, abs=1e-7), name
    assert s.derivatives["A_piston"] == 0.0
    ef = S.critical_force_elasticities(rpm, p)
    ev = S.critical_speed_elasticities(F, p)
    assert s.elasticities["critical_force"] == pytest.approx(ef, rel=1e-10)
    assert s.elasticities["critical_speed"] == pytest.approx(ev, rel=1e-10)
    # the critical pressure P_crit = F_crit / A_piston
    P = lambda q: math.log(boundary.critical_force(rpm, level=2, p=q) / q.A_piston)  # noqa: E731
    assert s.elasticities["critical_pressure"]["A_piston"] == pytest.approx(d_ln(P, p, "A_piston"), abs=1e-6)
    assert s.elasticities["critical_pressure"]["A_piston"] == pytest.approx(-1.0, abs=1e-9)
    assert s.elasticities["critical_pressure"]["k2"] == s.elasticities["critical_force"]["k2"]


def test_at_point_with_a_pressure_moves_the_clamp_force_with_the_piston():
    p, P, rpm = BRAKE_ONE, 2.0e6, 40.0
    F = P * p.A_piston
    s = S.at_point(F, rpm, p, pressure_held=True)
    assert s.held == "pressure"
    g = d_ln(lambda q: linear.growth_rate(P * q.A_piston, rpm, q), p, "A_piston")
    assert s.derivatives["A_piston"] == pytest.approx(g, rel=1e-5) and abs(g) > 0.1
    ev = s.elasticities["critical_speed"]["A_piston"]
    fd = d_ln(lambda q: math.log(boundary.critical_speed(P * q.A_piston, level=2, p=q)), p, "A_piston")
    assert ev == pytest.approx(fd, rel=1e-5)


def test_at_point_level_4_uses_the_level_4_boundary():
    p, F, rpm = BRAKE_ONE, 900.0, 40.0
    s = S.at_point(F, rpm, p, level=4)
    assert s.critical_force == pytest.approx(boundary.critical_force(rpm, level=4, p=p), rel=1e-10)
    fd = d_ln(lambda q: math.log(boundary.critical_force(rpm, level=4, p=q)), p, "k2")
    assert s.elasticities["critical_force"]["k2"] == pytest.approx(fd, rel=1e-5, abs=1e-7)


def test_at_point_refuses_zero_negative_and_non_finite_speeds():
    with pytest.raises(UsageError) as e:
        S.at_point(800.0, 0, DEFAULT)
    msg = str(e.value)
    n = linear.spectrum(800.0, 0.0, DEFAULT).n_unstable
    assert msg.startswith("at 0 rpm and 800 N the linings stick to the disc at rest")
    assert ("stable" if n == 0 else f"{n} unstable eigenvalues") in msg
    assert msg.endswith("give a disc speed > 0 rpm")
    with pytest.raises(UsageError, match="linings stick"):
        S.at_point(800.0, 0.0, DEFAULT)
    for bad in (-10.0, math.inf, math.nan, "40"):
        with pytest.raises(UsageError) as e:
            S.at_point(800.0, bad, DEFAULT)
        assert str(e.value) == f"the sensitivities need a disc speed > 0 rpm, got {bad!r}"
    # no clamp force at 0 rpm: not stuck, but no slope either
    with pytest.raises(UsageError, match="disc speed > 0"):
        S.at_point(0.0, 0.0, DEFAULT)
    # an integer speed is a speed
    assert S.at_point(800, 40, BRAKE_ONE).growth_rate == pytest.approx(
        S.at_point(800.0, 40.0, BRAKE_ONE).growth_rate)


def test_over_envelope_picks_the_point_with_the_largest_growth_rate():
    p = BRAKE_ONE
    forces, speeds = [300.0, 1100.0], [20.0, 150.0]
    worst, pts = S.over_envelope(forces, speeds, p)
    assert [(s.F, s.rpm) for s in pts] == [(f, v) for v in speeds for f in forces]
    g = [linear.growth_rate(f, v, p) for v in speeds for f in forces]
    assert worst.growth_rate == pytest.approx(max(g), abs=1e-9)
    assert max(g) - min(g) > 1.0
    assert worst is pts[int(np.argmax([s.growth_rate for s in pts]))]
    w2, _ = S.over_envelope([1100.0], [20.0], p, pressure_held=True)
    assert w2.held == "pressure"


def test_ranked_by_decreasing_magnitude_with_nan_last():
    s = S.Sensitivity(1.0, 1.0, "force", 0.0, 0.0, 1.0, 1.0,
                      {"a": 0.1, "b": -3.0, "c": 2.0, "d": math.nan},
                      {"critical_force": {"a": -5.0, "b": 1.0, "c": math.nan, "d": 0.5}})
    assert s.ranked("growth_rate") == ["b", "c", "a", "d"]
    assert s.ranked() == ["a", "b", "d", "c"]
    assert s.ranked("critical_force") == ["a", "b", "d", "c"]


# --------------------------------------------------------------------------- against the survivors of the first mutmut run

#: a lightly damped brake whose critical force at 25 rpm is below 1 N
LIGHT = DEFAULT.with_values(c6=0.5, delta_mu=1.0, c4=0.5, c5=0.5, c1=0.1, c2=0.1, c3=0.1).validated()


def test_the_stuck_refusal_counts_the_stuck_brake_s_unstable_eigenvalues():
    """The whole message, for the paper's brake (its stuck brake is stable) and for a light
    clamp force (0.5 N is a clamp force too)."""
    for F in (800.0, 0.5):
        n = linear.spectrum(F, 0.0, DEFAULT).n_unstable
        assert n == 0
        with pytest.raises(UsageError) as e:
            S.at_point(F, 0.0, DEFAULT)
        assert str(e.value) == (
            f"at 0 rpm and {F:g} N the linings stick to the disc at rest (the one rule for 0 rpm, "
            "as in stability and modes): the stuck brake, stable, has no sliding friction to "
            "differentiate; give a disc speed > 0 rpm")
    # no clamp force: nothing sticks, but there is no sliding speed either
    with pytest.raises(UsageError) as e:
        S.at_point(0.0, 0.0, DEFAULT)
    assert str(e.value) == "the sensitivities need a disc speed > 0 rpm, got 0.0"


def test_a_disc_speed_below_one_rpm_is_a_speed():
    s = S.at_point(800.0, 0.5, BRAKE_ONE)
    g = d_ln(lambda q: linear.growth_rate(800.0, 0.5, q), BRAKE_ONE, "k2")
    assert s.derivatives["k2"] == pytest.approx(g, rel=1e-5, abs=1e-7)


def test_at_point_level_4_uses_the_level_4_critical_speed_and_its_eigenvalue():
    p, rpm = BRAKE_ONE, 40.0
    F = 1.2 * boundary.critical_force(60.0, level=4, p=p)
    s = S.at_point(F, rpm, p, level=4)
    vc = boundary.critical_speed(F, level=4, p=p)
    assert 0 < vc < boundary.RPM_MAX and s.critical_speed == pytest.approx(vc, rel=1e-10)
    assert vc != pytest.approx(boundary.critical_speed(F, level=2, p=p))
    for name in ("k2", "c6"):
        fd = d_ln(lambda q: math.log(boundary.critical_speed(F, level=4, p=q)), p, name)
        assert s.elasticities["critical_speed"][name] == pytest.approx(fd, rel=1e-5, abs=1e-7), name
    e = S.critical_speed_elasticities(F, p, level=4)
    assert e == pytest.approx(s.elasticities["critical_speed"], rel=1e-9)


def test_elasticities_of_critical_values_below_one():
    """F_crit below 1 N and v_crit below 1 rpm are critical values like any other."""
    rpm = 25.0
    fc = boundary.critical_force(rpm, level=2, p=LIGHT)
    assert 0 < fc < 1.0
    e = S.critical_force_elasticities(rpm, LIGHT)
    fd = d_ln(lambda q: math.log(boundary.critical_force(rpm, level=2, p=q)), LIGHT, "delta_mu")
    assert e["delta_mu"] == pytest.approx(fd, rel=1e-4)
    p = BRAKE_ONE
    F = boundary.critical_force(0.5, level=2, p=p)
    vc = boundary.critical_speed(F, level=2, p=p)
    assert 0 < vc < 1.0
    e = S.critical_speed_elasticities(F, p)
    fd = d_ln(lambda q: math.log(boundary.critical_speed(F, level=2, p=q)), p, "k2")
    assert e["k2"] == pytest.approx(fd, rel=1e-4, abs=1e-7) and abs(fd) > 1e-3


def test_over_envelope_holds_the_force_unless_told_otherwise():
    worst, pts = S.over_envelope([900.0], [40.0], BRAKE_ONE)
    assert worst.held == "force" and worst.derivatives["A_piston"] == 0.0


def test_ranked_puts_a_nan_with_the_zero_effects():
    """A nan is no known effect: ranked as 0, after every nonzero one, in the given order."""
    s = S.Sensitivity(1.0, 1.0, "force", 0.0, 0.0, 1.0, 1.0,
                      {"a": math.nan, "b": 0.0, "c": -1.0, "d": 0.0}, {})
    assert s.ranked("growth_rate") == ["c", "a", "b", "d"]


def test_the_zero_slip_refusal_is_whole():
    with pytest.raises(UsageError) as e:
        S.friction_slope_derivative(800.0, 0.0, BRAKE_HI, "omega_s")
    assert str(e.value) == ("the sensitivities need a disc speed > 0 (at 0 the sliding "
                            "linearization has no slope to differentiate)")
