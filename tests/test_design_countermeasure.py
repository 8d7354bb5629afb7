"""Fast, FMU-free tests of harness.analysis.countermeasure (issue 23 s.7: the design suite under
mutmut).

The optimizer's logic is checked on a toy brake whose critical force is a known power law of
the free parameters (F_crit = F0(rpm) (k2/k2_0)^A (c6/c6_0)^B, its elasticities A and B), so
that the smallest change is found by a brute-force grid in milliseconds; the constraint's
gradient (the chain rule d c/d r_j = (e_j - [j = A_piston]) / (1 + r_j)) against central
differences of the real critical force; margins against F_crit / (P A_piston) - 1; the torque
per MPa against 2 mu_c A_piston R_E.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from discbrake7dof.physics import DEFAULT
from harness import units
from harness.analysis import boundary, plausibility
from harness.analysis import countermeasure as C
from harness.analysis import sensitivity as S
from harness.errors import UsageError
from harness.paper import DYNAMOMETER_DRAGS, ROLLING_RADIUS

K2, C6 = DEFAULT.k2, DEFAULT.c6
#: the toy's elasticities d ln F_crit / d ln p
EXPONENTS = {"k2": -1.5, "c6": 2.0}


def _toy_fc(rpm, level=2, *, p, F_max=boundary.F_MAX):
    """F_crit [N] of the toy brake: 400 N below 50 rpm, 1000 N above, none above 1000 rpm."""
    if rpm > 1000.0:
        return math.inf
    f0 = 400.0 if rpm < 50.0 else 1000.0
    return f0 * (p.k2 / K2) ** EXPONENTS["k2"] * (p.c6 / C6) ** EXPONENTS["c6"]


def _toy_elasticities(rpm, p, level=2, F_crit=None):
    return {n: EXPONENTS.get(n, 0.0) for n in S.NAMES}


@pytest.fixture
def toy(monkeypatch):
    monkeypatch.setattr(boundary, "critical_force", _toy_fc)
    monkeypatch.setattr(S, "critical_force_elasticities", _toy_elasticities)
    return _toy_fc


def _toy_worst_margin(rk, rc, env):
    """min_i F_crit,i / F_i - 1 of the toy brake changed by (rk, rc), from its definition."""
    p = DEFAULT.with_values(k2=K2 * (1 + rk), c6=C6 * (1 + rc))
    return min(_toy_fc(pt.rpm, p=p) / (pt.pressure * p.A_piston) - 1.0 for pt in env)


ENV = [C.EnvelopePoint(1.2e6, 25.0, "a"), C.EnvelopePoint(1.0e6, 25.0, "b"),
       C.EnvelopePoint(2.5e6, 80.0, "c")]


# --------------------------------------------------------------------------- envelope points

def test_envelope_point_pressure_force_and_description():
    pt = C.EnvelopePoint(1.5e6, 25.02436, "dyno")
    assert pt.pressure_mpa == 1.5
    assert pt.force(DEFAULT) == pytest.approx(1.5e6 * DEFAULT.A_piston)
    p = DEFAULT.with_values(A_piston=DEFAULT.A_piston * 2)
    assert pt.force(p) == pytest.approx(2 * pt.force(DEFAULT))
    kmh = 25.02436 * 2 * math.pi / 60 * ROLLING_RADIUS * 3.6  # v = Omega r
    assert pt.describe() == f"1.5 MPa, 25.02 rpm ({kmh:.3g} km/h) [dyno]"
    assert pt.describe(0.5) == f"1.5 MPa, 25.02 rpm ({kmh / ROLLING_RADIUS * 0.5:.3g} km/h) [dyno]"
    assert C.EnvelopePoint(2e6, 100.0).describe() == (
        f"2 MPa, 100 rpm ({100 * 2 * math.pi / 60 * ROLLING_RADIUS * 3.6:.3g} km/h)")


def test_in_model_range_is_a_sliding_disc_and_a_plausible_pressure():
    lo, hi = units.PLAUSIBLE_PRESSURE_FLOOR, units.PLAUSIBLE["pressure"]["hi"]
    assert C.in_model_range(C.EnvelopePoint(1e6, 25.0))
    assert C.in_model_range(C.EnvelopePoint(1e6, -25.0))  # reverse rotation slides too
    assert not C.in_model_range(C.EnvelopePoint(1e6, 0.0))
    assert C.in_model_range(C.EnvelopePoint(1e6, boundary.RPM_MAX * (1 - 1e-9)))
    assert not C.in_model_range(C.EnvelopePoint(1e6, boundary.RPM_MAX))
    assert not C.in_model_range(C.EnvelopePoint(1e6, -boundary.RPM_MAX))
    assert C.in_model_range(C.EnvelopePoint(lo, 25.0)) and C.in_model_range(C.EnvelopePoint(hi, 25.0))
    assert not C.in_model_range(C.EnvelopePoint(lo * (1 - 1e-9), 25.0))
    assert not C.in_model_range(C.EnvelopePoint(hi * (1 + 1e-9), 25.0))


def test_default_envelope_is_the_dyno_drags_at_the_rolling_radius():
    env = C.default_envelope()
    assert len(env) == len(DYNAMOMETER_DRAGS)
    for pt, d in zip(env, DYNAMOMETER_DRAGS):
        assert pt.pressure == d.pressure
        assert pt.rpm == pytest.approx(d.speed_kmh / 3.6 / ROLLING_RADIUS * 60 / (2 * math.pi), rel=1e-12)
        assert pt.label == (f"paper's dyno drag {d.speed_kmh:g} km/h, "
                            f"{'squeal' if d.squeal else 'quiet'} on the paper's brake")
    env2 = C.default_envelope(0.25)
    assert [pt.rpm for pt in env2] == pytest.approx([pt.rpm * ROLLING_RADIUS / 0.25 for pt in env])
    # a rolling radius that puts the drags beyond the model's speed range leaves them out
    tiny = C.default_envelope(1e-4)
    assert all(C.in_model_range(pt) for pt in tiny)
    assert len(tiny) < len(env)


def test_grid_envelope_is_every_pair_speeds_outer():
    env = C.grid_envelope([1e6, 2e6], [10, 50, 90])
    assert [(pt.pressure, pt.rpm) for pt in env] == [(P, v) for v in (10, 50, 90) for P in (1e6, 2e6)]
    assert all(type(pt.pressure) is float and type(pt.rpm) is float for pt in env)


def test_read_envelope_converts_km_h_at_the_rolling_radius_and_reads_rpm_as_rpm(tmp_path):
    f = tmp_path / "env.csv"
    f.write_text("pressure[MPa],speed[km/h]\n1.5,3\n# a comment\n1.0,10\n")
    env = C.read_envelope(f)
    assert [pt.pressure for pt in env] == pytest.approx([1.5e6, 1.0e6])
    rpm = lambda kmh, r: kmh / 3.6 / r * 60 / (2 * math.pi)  # noqa: E731
    assert [pt.rpm for pt in env] == pytest.approx([rpm(3, ROLLING_RADIUS), rpm(10, ROLLING_RADIUS)])
    assert [pt.label for pt in env] == ["line 2", "line 4"]
    env = C.read_envelope(f, rolling_radius=0.3)
    assert [pt.rpm for pt in env] == pytest.approx([rpm(3, 0.3), rpm(10, 0.3)])
    # a bare rpm column is in rpm, not rad/s
    g = tmp_path / "rpm.csv"
    g.write_text("pressure[MPa],rpm\n1.5,25\n2,150\n")
    env = C.read_envelope(g)
    assert [pt.pressure for pt in env] == pytest.approx([1.5e6, 2e6])
    assert [pt.rpm for pt in env] == pytest.approx([25.0, 150.0])
    g.write_text("pressure[bar],rpm[rad/s]\n15,10\n")
    (pt,) = C.read_envelope(g)
    assert pt.pressure == pytest.approx(1.5e6) and pt.rpm == pytest.approx(10 * 60 / (2 * math.pi))
    # a pressure in the wrong unit is refused, not read
    g.write_text("pressure[MPa],rpm\n1500000,25\n")
    with pytest.raises(UsageError, match="pressure"):
        C.read_envelope(g)


def test_check_envelope_refuses_an_empty_envelope_and_a_point_outside_the_model():
    with pytest.raises(UsageError) as e:
        C.check_envelope([])
    assert str(e.value) == ("the envelope is empty: give --pressures and --speeds(-kmh), or "
                            "--envelope FILE.csv")
    bad = C.EnvelopePoint(1e6, 0.0, "stopped")
    with pytest.raises(UsageError) as e:
        C.check_envelope([ENV[0], bad, C.EnvelopePoint(1e6, -1e5)])
    lo, hi = units.PLAUSIBLE_PRESSURE_FLOOR, units.PLAUSIBLE["pressure"]["hi"]
    assert str(e.value) == (f"envelope point {bad.describe()} is outside the model's range "
                            f"(disc speed > 0 and < {boundary.RPM_MAX:g} rpm, pressure "
                            f"{lo / 1e6:g}..{hi / 1e6:g} MPa)")
    C.check_envelope(ENV)  # no error


# --------------------------------------------------------------------------- margins

def test_margin_is_the_critical_force_over_the_clamp_force_minus_one():
    pt = C.default_envelope()[0]
    fc = boundary.critical_force(pt.rpm, level=2, p=DEFAULT)
    assert C.margin(pt, DEFAULT) == pytest.approx(fc / (pt.pressure * DEFAULT.A_piston) - 1.0, rel=1e-12)
    p = DEFAULT.with_values(A_piston=DEFAULT.A_piston * 0.5)
    assert C.margin(pt, p) == pytest.approx(fc / (pt.pressure * p.A_piston) - 1.0, rel=1e-12)
    assert C.margin(C.EnvelopePoint(1e6, 5000.0), DEFAULT) == math.inf  # nothing unstable
    assert C.margin(C.EnvelopePoint(0.0, 25.0), DEFAULT) == math.inf     # no load
    m = C.margins([pt, C.EnvelopePoint(1e6, 5000.0)], DEFAULT)
    assert isinstance(m, np.ndarray) and m[0] == C.margin(pt, DEFAULT) and m[1] == math.inf


# --------------------------------------------------------------------------- limits

def test_limits_give_the_changed_brake_clipped_to_the_box():
    lim = C.make_limits(("k2", "c6"), DEFAULT, max_change=0.2)
    assert lim.names == ("k2", "c6") and list(lim.lower) == [-0.2, -0.2] and list(lim.upper) == [0.2, 0.2]
    p = lim.parameters([0.1, -0.05])
    assert p.k2 == pytest.approx(K2 * 1.1) and p.c6 == pytest.approx(C6 * 0.95)
    assert p.m1 == DEFAULT.m1
    p = lim.parameters([0.5, -0.9])  # outside the box: at its edges
    assert p.k2 == pytest.approx(K2 * 1.2) and p.c6 == pytest.approx(C6 * 0.8)
    assert lim.values([0.1, -0.05]) == pytest.approx({"k2": K2 * 1.1, "c6": C6 * 0.95})
    assert all(type(v) is float for v in lim.values([0.1, 0.0]).values())


def test_make_limits_bounds_in_si_and_refusals():
    lim = C.make_limits(("k2", "c6"), DEFAULT, max_change=0.1, bounds={"k2": (K2 * 0.5, K2 * 3.0)})
    assert lim.lower == pytest.approx([-0.5, -0.1]) and lim.upper == pytest.approx([2.0, 0.1])
    lim = C.make_limits(("k2",), DEFAULT, bounds={"k2": (K2, K2 * 2)})
    assert lim.lower == pytest.approx([0.0]) and lim.upper == pytest.approx([1.0])
    with pytest.raises(UsageError) as e:
        C.make_limits(("k2",), DEFAULT, 0.1, bounds={"c6": (1, 2)})
    assert str(e.value) == "--bounds c6: not a free parameter (--free k2)"
    with pytest.raises(UsageError) as e:
        C.make_limits(("k2", "m9"), DEFAULT, 0.1)
    assert str(e.value) == "--free m9: not a physics parameter of the FMU"
    with pytest.raises(UsageError) as e:
        C.make_limits(("k2",), DEFAULT, bounds={"k2": (K2 * 1.1, K2 * 2)})
    assert str(e.value) == f"--bounds k2={K2 * 1.1:g}:{K2 * 2:g} does not contain its current value {K2:g}"
    with pytest.raises(UsageError) as e:
        C.make_limits(("c6",), DEFAULT)
    assert str(e.value) == "give a limit for c6: --max-change or --bounds c6=LO:HI"
    with pytest.raises(UsageError) as e:
        C.make_limits(("c6",), DEFAULT.with_values(c6=0.0), 0.1)
    assert str(e.value) == "--free c6: its value is 0; a relative change of 0 needs a value > 0"
    with pytest.raises(UsageError) as e:  # -100 % of a mass is no brake
        C.make_limits(("m1",), DEFAULT, max_change=1.0)
    msg = str(e.value)
    assert msg.startswith(f"the limit of m1 ({DEFAULT.m1 * 0:g}) is not a valid brake: ")
    with pytest.raises(UsageError, match=r"the limit of m1 \(.*\) is not a valid brake"):
        C.make_limits(("m1",), DEFAULT, bounds={"m1": (0.0, 1.0)})
    # the ends exactly: both valid
    lim = C.make_limits(("m1",), DEFAULT, max_change=0.99)
    assert lim.lower[0] == -0.99 and lim.upper[0] == 0.99


# --------------------------------------------------------------------------- constraints

def test_constraint_gradient_is_the_chain_rule_of_the_elasticities():
    """dc_i/dr_j against central differences of ln F_crit,i - ln(P_i A_piston) - ln(1 + m)
    at a change r != 0 (the 1/(1 + r_j) of d ln p_j = d r_j / (1 + r_j) matters), with
    A_piston free (its -1: F = P A_piston)."""
    env = [C.EnvelopePoint(1.2e6, 25.0), C.EnvelopePoint(1.5e6, 83.4)]
    lim = C.make_limits(("k2", "c6", "A_piston"), DEFAULT, max_change=0.3)
    r = np.array([0.15, -0.2, 0.1])
    m = np.array([0.1, 0.3])
    c, J = C._constraints(env, lim, m, r)
    p = lim.parameters(r)
    for i, pt in enumerate(env):
        fc = boundary.critical_force(pt.rpm, level=2, p=p)
        assert c[i] == pytest.approx(math.log(fc) - math.log(pt.pressure * p.A_piston) - math.log1p(m[i]),
                                     rel=1e-12, abs=1e-12)
    h = 1e-5
    for j in range(3):
        e = np.zeros(3)
        e[j] = h
        fd = (C._constraints(env, lim, m, r + e)[0] - C._constraints(env, lim, m, r - e)[0]) / (2 * h)
        assert J[:, j] == pytest.approx(fd, rel=1e-5, abs=1e-8), lim.names[j]
        assert np.all(np.abs(fd) > 1e-3)
    # one margin for all points is broadcast
    c1, _ = C._constraints(env, lim, 0.1, r)
    assert c1[0] == pytest.approx(c[0]) and c1[1] == pytest.approx(c[1] + math.log(1.3) - math.log(1.1))


def test_constraint_where_no_force_is_unstable_is_capped_and_flat():
    env = [C.EnvelopePoint(1.2e6, 5000.0)]
    lim = C.make_limits(("k2", "A_piston"), DEFAULT, max_change=0.3)
    r = np.array([0.1, 0.1])
    c, J = C._constraints(env, lim, 0.2, r)
    F = 1.2e6 * DEFAULT.A_piston * 1.1
    assert c[0] == pytest.approx(math.log(boundary.F_MAX) - math.log(F) - math.log(1.2))
    assert np.all(J == 0.0)


def test_constraint_where_the_brake_is_unstable_without_load_is_the_floor(monkeypatch):
    monkeypatch.setattr(boundary, "critical_force", lambda rpm, level=2, *, p, F_max=1e7: 0.0)
    lim = C.make_limits(("k2",), DEFAULT, max_change=0.3)
    c, J = C._constraints([ENV[0]], lim, 0.1, [0.0])
    assert c[0] == -math.log(boundary.F_MAX) and np.all(J == 0.0)


def test_constraints_of_the_toy_are_its_power_law(toy):
    lim = C.make_limits(("k2", "c6", "A_piston"), DEFAULT, max_change=0.3)
    r = np.array([-0.1, 0.2, -0.05])
    c, J = C._constraints(ENV[:1], lim, 0.1, r)
    fc = 400.0 * 0.9 ** -1.5 * 1.2 ** 2
    assert c[0] == pytest.approx(math.log(fc / (1.2e6 * DEFAULT.A_piston * 0.95)) - math.log(1.1))
    assert J[0] == pytest.approx([-1.5 / 0.9, 2.0 / 1.2, -1.0 / 0.95])
    # r outside the box: evaluated (and differentiated) at the box's edge
    c2, J2 = C._constraints(ENV[:1], lim, 0.1, [-0.5, 0.2, -0.05])
    assert J2[0, 0] == pytest.approx(-1.5 / 0.7)


# --------------------------------------------------------------------------- torque

def test_torque_log_change_is_ln_t_over_t0_with_its_gradient():
    lim = C.make_limits(("A_piston", "k2", "R_E", "mu_c"), DEFAULT, max_change=0.3)
    r = np.array([0.2, 0.1, -0.1, 0.05])
    h, g = C._torque_log_change(lim, r)
    T0 = plausibility.torque_per_mpa(DEFAULT)
    assert h == pytest.approx(math.log(plausibility.torque_per_mpa(lim.parameters(r)) / T0), rel=1e-12)
    assert type(h) is float
    eps = 1e-6
    for j in range(4):
        e = np.zeros(4)
        e[j] = eps
        fd = (C._torque_log_change(lim, r + e)[0] - C._torque_log_change(lim, r - e)[0]) / (2 * eps)
        assert g[j] == pytest.approx(fd, rel=1e-6, abs=1e-12)
    assert g[1] == 0.0


def test_project_holds_the_torque_exactly_and_stays_in_the_box():
    lim = C.make_limits(("A_piston", "k2", "R_E"), DEFAULT, max_change=0.3)
    r = np.array([0.1, 0.5, 0.02])
    free = C._project(lim, r, False)
    assert list(free) == [0.1, 0.3, 0.02]  # clipped only
    held = C._project(lim, r, True)
    T0 = plausibility.torque_per_mpa(DEFAULT)
    assert plausibility.torque_per_mpa(lim.parameters(held)) == pytest.approx(T0, rel=1e-13)
    assert held[1] == 0.3  # not a torque parameter: untouched
    # shared equally in ln(1 + r) by the torque parameters
    assert math.log1p(held[0]) - math.log1p(0.1) == pytest.approx(math.log1p(held[2]) - math.log1p(0.02))
    assert C._holds(lim, held, True) and not C._holds(lim, r, True) and C._holds(lim, r, False)
    # nothing free acts on the torque: nothing to move
    lim2 = C.make_limits(("k2", "c6"), DEFAULT, max_change=0.3)
    assert list(C._project(lim2, [0.1, -0.1], True)) == [0.1, -0.1]
    # the tolerance: 1e-9 of ln T/T0 holds, 1e-8 does not
    lim3 = C.make_limits(("A_piston",), DEFAULT, max_change=0.3)
    assert C._holds(lim3, [math.expm1(0.5e-9)], True)
    assert not C._holds(lim3, [math.expm1(1e-8)], True)


# --------------------------------------------------------------------------- starts

def test_sample_is_the_zero_change_the_axes_the_corners_and_seeded_points():
    lim = C.make_limits(("k2", "c6", "m1"), DEFAULT, max_change=0.2)
    lim.upper[2] = 0.5
    s = C._sample(lim, 10, 3)
    k = 3
    assert s.shape == (1 + 2 * k + 2 ** k + 10, k)
    assert np.all(s[0] == 0)
    axes = s[1:1 + 2 * k]
    for j in range(k):
        assert list(axes[2 * j]) == [lim.lower[j] if i == j else 0.0 for i in range(k)]
        assert list(axes[2 * j + 1]) == [lim.upper[j] if i == j else 0.0 for i in range(k)]
    corners = {tuple(x) for x in s[1 + 2 * k:1 + 2 * k + 2 ** k]}
    assert corners == {(a, b, c) for a in (-0.2, 0.2) for b in (-0.2, 0.2) for c in (-0.2, 0.5)}
    rand = s[1 + 2 * k + 2 ** k:]
    assert np.all(rand >= lim.lower) and np.all(rand <= lim.upper)
    assert len({tuple(x) for x in rand}) == 10
    assert np.array_equal(C._sample(lim, 10, 3), s)
    assert not np.array_equal(C._sample(lim, 10, 4)[-10:], rand)
    # random points spread over the whole box (not only its lower part)
    big = C._sample(lim, 400, 0)[-400:]
    assert big[:, 2].max() > 0.4 and big[:, 2].min() < -0.15
    # more than 6 free parameters: no corners
    lim7 = C.make_limits(("k1", "k2", "k3", "k4", "k5", "k6", "c6"), DEFAULT, max_change=0.1)
    assert C._sample(lim7, 5, 0).shape == (1 + 14 + 5, 7)
    lim6 = C.make_limits(("k1", "k2", "k3", "k4", "k5", "k6"), DEFAULT, max_change=0.1)
    assert C._sample(lim6, 5, 0).shape == (1 + 12 + 64 + 5, 6)


def test_findings_are_plausibility_s_at_the_envelope_without_a_unit_slip():
    p = DEFAULT.with_values(k2=DEFAULT.k2 * 0.01)
    env = [C.EnvelopePoint(1.8e6, 25.0)]
    ref = plausibility.findings(p, forces=[1.8e6 * p.A_piston], speeds_rpm=[25.0])
    got = C._findings(env, p)
    assert ref and [f.name for f in got] == [f.name for f in ref]
    assert all(f.slip == "" for f in got)
    assert [f.quantity for f in got] == [f.quantity for f in ref]
    assert C._findings(env, DEFAULT) == []


# --------------------------------------------------------------------------- design

def test_design_finds_the_smallest_change_against_a_brute_force_grid(toy):
    env = ENV
    lim = C.make_limits(("k2", "c6"), DEFAULT, max_change=0.3)
    m = 0.1
    cm = C.design(env, lim, m, samples=6)
    assert cm.feasible and cm.blocking == [] and cm.margin == m
    assert set(cm.change) == {"k2", "c6"} and all(type(x) is float for x in cm.change.values())
    r = np.array([cm.change["k2"], cm.change["c6"]])
    assert cm.norm_value == pytest.approx(float(np.linalg.norm(r)))
    assert _toy_worst_margin(*r, env) >= m - 1e-9
    assert cm.margin_after == pytest.approx([_toy_worst_margin(*r, [pt]) for pt in env])
    assert cm.best_margin == pytest.approx(cm.margin_after.min())
    assert cm.best_margin == pytest.approx(m, abs=1e-5)  # the margin binds at the optimum
    assert cm.margin_before == pytest.approx([_toy_worst_margin(0, 0, [pt]) for pt in env])
    assert list(cm.required) == [m] * 3
    assert cm.parameters.k2 == pytest.approx(K2 * (1 + r[0])) and cm.parameters.c6 == pytest.approx(C6 * (1 + r[1]))
    axis = np.linspace(-0.3, 0.3, 81)
    best = min(math.hypot(a, b) for a in axis for b in axis if _toy_worst_margin(a, b, env) >= m)
    h = axis[1] - axis[0]
    assert cm.norm_value <= best + 1e-9 and best <= cm.norm_value + math.sqrt(2) * h
    # the analytic optimum: minimize |r| on A ln(1+rk) + B ln(1+rc) = ln(1.2 * 1.1 / 0.9) ...
    assert cm.change["k2"] < 0 < cm.change["c6"]
    assert cm.norm == C.NORM and cm.findings == [] and not cm.hold_torque


def test_design_needs_no_change_where_the_envelope_already_has_its_margin(toy):
    env = [C.EnvelopePoint(0.5e6, 25.0)]
    lim = C.make_limits(("k2", "c6"), DEFAULT, max_change=0.3)
    cm = C.design(env, lim, 0.1, samples=4)
    assert cm.feasible and cm.norm_value == pytest.approx(0.0, abs=1e-8)
    assert cm.margin_after == pytest.approx(cm.margin_before)


def test_design_with_a_margin_per_point(toy):
    lim = C.make_limits(("k2", "c6"), DEFAULT, max_change=0.3)
    m = np.array([0.0, 0.0, 0.5])
    cm = C.design(ENV, lim, m, samples=4)
    assert cm.feasible and cm.margin == 0.0 and list(cm.required) == [0.0, 0.0, 0.5]
    assert np.all(cm.margin_after >= m - 1e-9)
    assert cm.margin_after[2] == pytest.approx(0.5, abs=1e-5)  # the point that asks more binds


def test_design_refuses_a_margin_of_minus_100_percent_or_worse():
    lim = C.make_limits(("k2",), DEFAULT, max_change=0.3)
    for m in (-1.0, -2.0, math.nan, math.inf):
        with pytest.raises(UsageError) as e:
            C.design(ENV, lim, m)
        assert str(e.value) == f"--margin must be > -100 %, got {m!r}"
    with pytest.raises(UsageError, match="--margin"):
        C.design(ENV, lim, [0.1, -1.5, 0.1])
    with pytest.raises(UsageError, match="envelope is empty"):
        C.design([], lim, 0.1)


def test_when_nothing_works_design_maximizes_the_worst_margin_and_names_the_blockers(toy):
    lim = C.make_limits(("k2",), DEFAULT, max_change=0.1)
    m = 0.5
    cm = C.design(ENV, lim, m, samples=4)
    assert not cm.feasible
    grid = [_toy_worst_margin(r, 0.0, ENV) for r in np.linspace(-0.1, 0.1, 201)]
    assert cm.best_margin == pytest.approx(max(grid), abs=1e-6) and cm.best_margin < m
    assert cm.change["k2"] == pytest.approx(-0.1, abs=1e-6)  # the softer k2 raises F_crit here
    assert cm.blocking == [i for i, a in enumerate(cm.margin_after) if a < m] and cm.blocking
    assert cm.norm_value == pytest.approx(abs(cm.change["k2"]))
    assert cm.margin == m and list(cm.required) == [m] * 3


def test_design_holding_the_torque_moves_the_torque_parameters_only_together(toy):
    """Toy: F_crit does not depend on A_piston, the clamp force does (F = P A_piston): a
    smaller piston helps, but holding the torque forbids it unless R_E makes up for it."""
    lim = C.make_limits(("A_piston", "R_E"), DEFAULT, max_change=0.3)
    free = C.design(ENV[:1], lim, 0.1, samples=4)
    assert free.feasible and free.change["A_piston"] < 0
    held = C.design(ENV[:1], lim, 0.1, samples=4, hold_torque=True)
    assert held.hold_torque and held.torque_change == pytest.approx(0.0, abs=1e-9)
    # with R_E up by as much as A_piston is down the torque holds and the margin is reached
    assert held.feasible and held.change["A_piston"] < 0 < held.change["R_E"]
    assert math.log1p(held.change["A_piston"]) == pytest.approx(-math.log1p(held.change["R_E"]), abs=1e-9)
    # on the manifold T = T0 the norm grows with |r_A|: the optimum is where the margin binds,
    # 1 + r_A = F_crit / (P A_piston (1 + m)), and R_E makes up for it
    a = 400.0 / (1.2e6 * DEFAULT.A_piston * 1.1) - 1.0
    assert held.change["A_piston"] == pytest.approx(a, abs=1e-5)
    assert held.change["R_E"] == pytest.approx(1.0 / (1.0 + a) - 1.0, abs=1e-5)
    assert free.change["A_piston"] == pytest.approx(a, abs=1e-5) and free.change["R_E"] == pytest.approx(0.0, abs=1e-6)
    assert held.norm_value >= free.norm_value - 1e-9
    assert held.torque_before == pytest.approx(plausibility.torque_per_mpa(DEFAULT))
    assert held.torque_after == pytest.approx(plausibility.torque_per_mpa(held.parameters))
    assert free.torque_change == pytest.approx(free.torque_after / free.torque_before - 1.0)
    assert free.torque_change < -0.01


def test_holding_the_torque_with_the_piston_alone_free_is_infeasible_at_no_change(toy):
    lim = C.make_limits(("A_piston",), DEFAULT, max_change=0.3)
    cm = C.design(ENV[:1], lim, 0.1, samples=4, hold_torque=True)
    assert not cm.feasible and cm.change["A_piston"] == pytest.approx(0.0, abs=1e-12)
    assert cm.hold_torque and cm.blocking == [0]
    assert cm.best_margin == pytest.approx(_toy_worst_margin(0, 0, ENV[:1]))


def test_worst_points_are_the_lowest_margins_before_and_after():
    cm = C.Countermeasure(ENV * 2, None, 0.1, True, {}, DEFAULT,
                          np.array([0.5, -0.2, 0.3, 0.0, 0.9, 1.0]),
                          np.array([0.2, 0.15, 0.11, 0.4, 0.1, 0.3]), 0.0)
    assert C.worst_points(cm, 1) == [1, 4]
    assert C.worst_points(cm, 2) == [1, 2, 3, 4]
    assert C.worst_points(cm, 0) == []
    assert all(type(i) is int for i in C.worst_points(cm, 2))


# --------------------------------------------------------------------------- robust

def test_instability_probability_is_the_monte_carlo_s_at_each_point():
    from harness.analysis import uncertainty as unc

    env = [C.EnvelopePoint(1.5e6, 25.0), C.EnvelopePoint(1.3e6, 25.0), C.EnvelopePoint(1.5e6, 83.4)]
    rb = C.Robust(0.2, samples=40, seed=3)
    prob, ratio = C.instability_probability(env, DEFAULT, rb)
    forces = sorted({pt.force(DEFAULT) for pt in env})
    speeds = sorted({pt.rpm for pt in env})
    res = unc.monte_carlo(40, 3, forces=forces, speeds=speeds, base=DEFAULT, scheduler="serial", workers=1)
    for k, pt in enumerate(env):
        i, j = speeds.index(pt.rpm), forces.index(pt.force(DEFAULT))
        assert prob[k] == res.probability[i, j]
        q = np.quantile(res.f_crit[:, i], 0.2)
        assert ratio[k] == pytest.approx(boundary.critical_force(pt.rpm, level=2, p=DEFAULT) / q)
    assert 0 <= prob.min() and prob.max() <= 1 and prob[0] > prob[1]  # more load, more samples unstable


def _fake_probability(q):
    """P(unstable) = 0.5 where the margin is below q, else 0; the ratio asks for margin q."""
    def f(points, p, robust):
        m = C.margins(points, p)
        return np.where(m < q - 1e-9, 0.5, 0.0), np.full(len(points), 1.0 + q)
    return f


def test_design_robust_raises_the_margin_until_the_probability_is_met(toy, monkeypatch):
    monkeypatch.setattr(C, "instability_probability", _fake_probability(0.4))
    lim = C.make_limits(("k2", "c6"), DEFAULT, max_change=0.5)
    rb = C.Robust(0.1, samples=10)
    cm = C.design_robust(ENV, lim, 0.05, rb)
    assert cm.feasible and cm.robust is rb and cm.margin == 0.05
    assert np.all(cm.probability_after <= 0.1) and np.any(cm.probability_before > 0.1)
    assert cm.margin_after.min() >= 0.4 * (1 + 1e-3) - 1e-6
    plain = C.design(ENV, lim, 0.05)
    assert cm.norm_value > plain.norm_value + 0.01


def test_design_robust_that_cannot_meet_the_probability_names_the_points(toy, monkeypatch):
    monkeypatch.setattr(C, "instability_probability", _fake_probability(0.4))
    lim = C.make_limits(("k2", "c6"), DEFAULT, max_change=0.5)
    cm = C.design_robust(ENV, lim, 0.05, C.Robust(0.1), iterations=1)
    # one iteration: the margin 0.05 is met, the probability is not
    assert not cm.feasible and cm.blocking == [i for i in range(3) if cm.probability_after[i] > 0.1]
    assert cm.blocking
    lim = C.make_limits(("k2",), DEFAULT, max_change=0.05)
    cm = C.design_robust(ENV, lim, 0.05, C.Robust(0.1))
    assert not cm.feasible  # the margin itself is out of reach: no second try


def test_design_robust_refuses_a_probability_outside_0_1():
    lim = C.make_limits(("k2",), DEFAULT, max_change=0.3)
    for pr in (0.0, 1.0, 1.5, -0.1):
        with pytest.raises(UsageError) as e:
            C.design_robust(ENV, lim, 0.1, C.Robust(pr))
        assert str(e.value) == f"--probability must be between 0 and 1, got {pr:g}"


# --------------------------------------------------------------------------- against the survivors of the first mutmut run

def test_read_envelope_refuses_a_pressure_in_the_wrong_unit_naming_the_file_and_column(tmp_path):
    g = tmp_path / "env.csv"
    g.write_text("pressure[MPa],rpm\n1500000,25\n")
    with pytest.raises(UsageError) as e:
        C.read_envelope(g)
    msg = str(e.value)
    assert msg.startswith(f"{g}: column pressure[MPa]: 1500000 MPa is not plausible for a brake "
                          "line pressure (0 to 25 MPa): did you mean Pa?")


def test_worst_points_break_ties_in_envelope_order():
    """Many points with the same margin (duplicated drags, or no unstable force): the first
    ones in the envelope are named."""
    before = np.full(300, np.inf)
    before[::3] = 1.0
    after = np.full(300, np.inf)
    after[1::3] = 0.5
    cm = C.Countermeasure([ENV[0]] * 300, None, 0.1, True, {}, DEFAULT, before, after, 0.0)
    assert C.worst_points(cm, 3) == [0, 1, 3, 4, 6, 7]


class _Probability:
    """A stub of instability_probability: P(unstable) = robust.probability exactly where the
    margin reaches q (the P-quantile of the sampled F_crit lies a factor 1 + q below the
    nominal one), else 0.5; its ratio asks for margin q, or with `step` only `step` more than
    the point has (a slowly converging Monte Carlo). Records the brakes it was asked about."""

    def __init__(self, q, robust, step=None):
        self.q, self.robust, self.step, self.calls = q, robust, step, []

    def __call__(self, points, p, robust):
        assert robust is self.robust
        self.calls.append(p)
        m = C.margins(points, p)
        prob = np.where(m >= self.q - 1e-9, robust.probability, 0.5)
        need = np.full(len(points), self.q) if self.step is None else np.minimum(m + self.step, self.q)
        return prob, 1.0 + need


def test_design_robust_asks_the_quantile_s_margin_and_stops_when_the_probability_is_met(toy, monkeypatch):
    rb = C.Robust(0.05, samples=10)
    stub = _Probability(0.4, rb)
    monkeypatch.setattr(C, "instability_probability", stub)
    lim = C.make_limits(("k2", "c6"), DEFAULT, max_change=0.5)
    cm = C.design_robust(ENV, lim, 0.05, rb)
    # P(unstable) <= P is met with equality: feasible
    assert cm.feasible is True and np.all(cm.probability_after == 0.05)
    assert list(cm.probability_before) == [0.5, 0.5, 0.5]
    # the margin the quantile asks for (with its 0.1 % to spare), and no more
    assert cm.margin_after.min() == pytest.approx(1.4 * 1.001 - 1.0, abs=1e-5)
    assert cm.margin == 0.05 and cm.robust is rb and not cm.hold_torque
    # the base brake, then one design that missed P, then the one that met it
    assert len(stub.calls) == 3 and stub.calls[0] is DEFAULT


def test_design_robust_tries_at_most_iterations_designs(toy, monkeypatch):
    rb = C.Robust(0.05)
    stub = _Probability(0.4, rb, step=0.05)
    monkeypatch.setattr(C, "instability_probability", stub)
    lim = C.make_limits(("k2", "c6"), DEFAULT, max_change=0.5)
    cm = C.design_robust(ENV, lim, 0.0, rb)  # default: at most 6 designs
    assert len(stub.calls) == 1 + 6
    assert cm.feasible is False
    assert cm.blocking == [i for i in range(3) if cm.probability_after[i] > 0.05] == [0]
    cm = C.design_robust(ENV, lim, 0.0, rb, iterations=10)
    assert cm.feasible and cm.margin_after.min() >= 0.4 - 1e-6


def test_design_robust_holds_the_torque_when_asked_and_only_then(toy, monkeypatch):
    rb = C.Robust(0.05)
    monkeypatch.setattr(C, "instability_probability", _Probability(0.2, rb))
    lim = C.make_limits(("A_piston", "R_E"), DEFAULT, max_change=0.5)
    free = C.design_robust(ENV[:1], lim, 0.0, rb)
    assert free.feasible and not free.hold_torque and free.torque_change < -0.01
    held = C.design_robust(ENV[:1], lim, 0.0, rb, hold_torque=True)
    assert held.feasible and held.hold_torque and held.torque_change == pytest.approx(0.0, abs=1e-9)


def test_project_keeps_every_change_inside_its_limits():
    lim = C.make_limits(("A_piston", "R_E", "mu_c"), DEFAULT, max_change=0.3,
                        bounds={"R_E": (DEFAULT.R_E * 0.7, DEFAULT.R_E * 2.0),
                                "mu_c": (DEFAULT.mu_c * 0.7, DEFAULT.mu_c * 2.0)})
    # below the lower limit: clipped up, with or without the hold
    assert C._project(lim, [-0.5, 0.0, 0.0], False)[0] == -0.3
    # holding the torque would move A_piston below its limit (-0.3 with R_E and mu_c up), or
    # above it (+0.3 with R_E and mu_c down): kept inside
    for r in ([-0.3, 0.3, 0.5], [0.3, -0.3, -0.3]):
        x = C._project(lim, r, True)
        assert np.all(x >= lim.lower) and np.all(x <= lim.upper), r
    x = C._project(lim, [-0.3, 0.3, 0.5], True)
    assert x[0] == -0.3  # at its lower limit, not below
    x = C._project(lim, [0.3, -0.3, -0.3], True)
    assert x[0] == 0.3


def _toy_exact_optimum(env, m, lo_k=-0.3, hi_k=0.3):
    """The smallest |r| of the toy with margin m at every point, solved independently: the
    binding point's constraint A ln(1 + rk) + B ln(1 + rc) = L gives rc(rk), and |r(rk)| is
    minimized over rk in [lo_k, hi_k] by a bounded scalar search."""
    from scipy.optimize import minimize_scalar

    A, B = EXPONENTS["k2"], EXPONENTS["c6"]
    need = max(math.log(pt.pressure * DEFAULT.A_piston * (1 + m) / _toy_fc(pt.rpm, p=DEFAULT))
               for pt in env)
    rc = lambda rk: math.expm1((need - A * math.log1p(rk)) / B)  # noqa: E731
    res = minimize_scalar(lambda rk: math.hypot(rk, rc(rk)), bounds=(lo_k, hi_k),
                          method="bounded", options={"xatol": 1e-12})
    return res.x, rc(res.x)


def test_design_s_optimum_is_the_exact_minimum_norm_change(toy):
    lim = C.make_limits(("k2", "c6"), DEFAULT, max_change=0.3)
    cm = C.design(ENV, lim, 0.1, samples=4)
    rk, rc = _toy_exact_optimum(ENV, 0.1 + C.SLACK)
    assert cm.change["k2"] == pytest.approx(rk, abs=1e-6)
    assert cm.change["c6"] == pytest.approx(rc, abs=1e-6)


def test_design_s_optimum_on_the_edge_of_the_box(toy):
    """k2 may change by 2 % only: the optimum uses all of it and c6 makes up the rest."""
    lim = C.make_limits(("k2", "c6"), DEFAULT, max_change=0.3, bounds={"k2": (K2 * 0.98, K2 * 1.02)})
    cm = C.design(ENV, lim, 0.1, samples=4)
    assert cm.feasible
    rk, rc = _toy_exact_optimum(ENV, 0.1 + C.SLACK, -0.02, 0.02)
    assert rk == pytest.approx(-0.02, abs=1e-6)
    assert cm.change["k2"] == pytest.approx(-0.02, abs=1e-7)
    assert cm.change["c6"] == pytest.approx(rc, abs=1e-6)
    assert cm.parameters.k2 >= K2 * 0.98 * (1 - 1e-12)


def test_when_nothing_works_the_best_worst_margin_balances_two_opposed_points(monkeypatch):
    """Two points that want k2 changed in opposite directions (F_crit ~ k2^-1.5 at 25 rpm,
    ~ k2^+1.5 at 80 rpm), a margin neither can have: the best reachable worst margin is where
    their margins are equal, inside the box, not at a sampled start."""
    def fc(rpm, level=2, *, p, F_max=boundary.F_MAX):
        s = -1.5 if rpm < 50.0 else 1.5
        return (400.0 if rpm < 50.0 else 600.0) * (p.k2 / K2) ** s

    def el(rpm, p, level=2, F_crit=None):
        return {n: ((-1.5 if rpm < 50.0 else 1.5) if n == "k2" else 0.0) for n in S.NAMES}

    monkeypatch.setattr(boundary, "critical_force", fc)
    monkeypatch.setattr(S, "critical_force_elasticities", el)
    env = [C.EnvelopePoint(1.2e6, 25.0), C.EnvelopePoint(1.5e6, 80.0)]
    lim = C.make_limits(("k2",), DEFAULT, max_change=0.3)
    cm = C.design(env, lim, 1.0, samples=3)
    assert not cm.feasible
    F = [pt.pressure * DEFAULT.A_piston for pt in env]
    # equal margins: 400 (1 + r)^-1.5 / F_a = 600 (1 + r)^1.5 / F_c
    r = (400.0 * F[1] / (600.0 * F[0])) ** (1 / 3.0) - 1.0
    assert -0.3 < r < 0.3 and abs(r) > 0.01
    assert cm.change["k2"] == pytest.approx(r, abs=1e-6)
    assert cm.best_margin == pytest.approx(400.0 * (1 + r) ** -1.5 / F[0] - 1.0, abs=1e-8)
    assert cm.margin_after[0] == pytest.approx(cm.margin_after[1], abs=1e-8)
    assert cm.blocking == [0, 1]
