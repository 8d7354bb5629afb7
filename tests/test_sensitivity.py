"""``discbrake sensitivity``: the analytic sensitivities (left/right eigenvectors, implicit
function theorem) against central finite differences of the full computation at random valid
brakes (m1 != m2, delta != 1) (issue 17, item 2)."""
from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from discbrake7dof import physics
from discbrake7dof.physics import DEFAULT, RPM
from harness.analysis import boundary, linear
from harness.analysis import sensitivity as S
from harness.cli import main

H = 1e-5  # step in ln p of the central differences


def random_brake(rng, delta_range=(0.75, 1.6)):
    values = {k: v * float(np.exp(rng.uniform(-0.25, 0.25))) for k, v in DEFAULT.as_dict().items()}
    values["m2"] = values["m1"] * float(rng.uniform(1.1, 1.6))
    values["delta"] = float(rng.uniform(*delta_range))
    if abs(values["delta"] - 1.0) < 0.05:
        values["delta"] += 0.1
    return DEFAULT.with_values(**values).validated()


def scaled(p, name, factor):
    return p.with_values(**{name: getattr(p, name) * factor})


def central(f, p, name):
    """d f / d ln p by central differences in ln p."""
    return (f(scaled(p, name, math.exp(H))) - f(scaled(p, name, math.exp(-H)))) / (2 * H)


BRAKES = [random_brake(np.random.default_rng(seed)) for seed in (1, 2, 3, 4)]


@pytest.mark.parametrize("p", BRAKES, ids=[f"brake{i}" for i in range(len(BRAKES))])
def test_jacobian_derivative_is_the_parameter_derivative_of_physics_jacobian(p):
    F, Omega = 700.0, 60.0 * RPM
    assert p.m1 != p.m2 and p.delta != 1.0
    jac = lambda q, F=F, Om=Omega: np.array(physics.jacobian(F, Om, q))  # noqa: E731
    for name in S.NAMES:
        fd = central(jac, p, name)
        an = S.jacobian_derivative(F, Omega, p, name)
        assert np.allclose(an, fd, rtol=1e-6, atol=1e-6 * max(1.0, np.abs(an).max())), name
    for name, f in ((S.LOAD, lambda x: jac(p, F * x)), (S.SPEED, lambda x: jac(p, F, Omega * x))):
        fd = (f(math.exp(H)) - f(math.exp(-H))) / (2 * H)
        assert np.allclose(S.jacobian_derivative(F, Omega, p, name), fd, rtol=1e-6, atol=1e-9), name


@pytest.mark.parametrize("p", BRAKES, ids=[f"brake{i}" for i in range(len(BRAKES))])
@pytest.mark.parametrize("F,rpm", [(900.0, 40.0), (500.0, 120.0)])
def test_growth_rate_and_critical_force_against_finite_differences(p, F, rpm):
    s = S.at_point(F, rpm, p)
    lam = np.sort(linear.eigenvalues(F, rpm * RPM, p).real)[::-1]
    assert lam[0] - lam[2] > 1e-3  # the least stable pair is separated: its derivative is defined
    n_nonzero = 0
    for name in S.NAMES:
        g = central(lambda q: linear.growth_rate(F, rpm, q), p, name)
        assert s.derivatives[name] == pytest.approx(g, rel=1e-5, abs=1e-6), name
        n_nonzero += abs(g) > 1e-3
    assert n_nonzero >= 8  # not a test of zeros
    assert 0 < s.critical_force < math.inf
    for name in S.NAMES:
        e = central(lambda q: math.log(boundary.critical_force(rpm, level=2, p=q)), p, name)
        assert s.elasticities["critical_force"][name] == pytest.approx(e, rel=1e-5, abs=1e-6), name
    assert s.elasticities["critical_force"]["delta_mu"] != pytest.approx(0.0)


@pytest.mark.parametrize("seed", [11, 12, 13])
def test_critical_speed_against_finite_differences(seed):
    """delta = 1 (boundary.critical_speed needs it, see sensitivity.critical_speed), m1 != m2."""
    p = random_brake(np.random.default_rng(seed)).with_values(delta=1.0)
    F = 1.3 * boundary.critical_force(60.0, level=2, p=p)
    s = S.at_point(F, 60.0, p)
    assert 60.0 < s.critical_speed < boundary.RPM_MAX
    n_nonzero = 0
    # not delta: off delta = 1 boundary.critical_speed gives 0 or nothing (see the next test,
    # which checks the delta elasticity at the upper edge of the unstable band)
    for name in (n for n in S.NAMES if n != "delta"):
        e = central(lambda q: math.log(boundary.critical_speed(F, level=2, p=q)), p, name)
        assert s.elasticities["critical_speed"][name] == pytest.approx(e, rel=1e-5, abs=1e-6), name
        n_nonzero += abs(e) > 1e-3
    assert n_nonzero >= 8


def test_critical_speed_formula_at_the_upper_edge_of_a_band_for_delta_above_1():
    """delta > 1: the friction slope vanishes at rest, instability is a band of speeds; the
    implicit-function elasticity at its upper edge against finite differences of that edge."""
    p = random_brake(np.random.default_rng(7), (1.2, 1.5))
    F, v_in = 1200.0, 40.0
    edge = lambda q: brentq(lambda v: boundary.ordered_real_part(F, v, level=2, p=q), v_in,  # noqa: E731
                            boundary.RPM_MAX, xtol=1e-12, rtol=1e-14)
    assert boundary.ordered_real_part(F, v_in, level=2, p=p) > 0
    vc = edge(p)
    e = S.critical_speed_elasticities(F, p, rpm_crit=vc)
    for name in S.NAMES:
        fd = central(lambda q: math.log(edge(q)), p, name)
        assert e[name] == pytest.approx(fd, rel=1e-5, abs=1e-6), name
    assert math.isnan(S.critical_speed(F, p.with_values(delta=0.8)))


def test_a_load_held_as_pressure_lets_the_piston_area_move_the_clamp_force():
    p = BRAKES[0]
    P, rpm = 1.5e6, 30.0
    s = S.at_point(P * p.A_piston, rpm, p, pressure_held=True)
    g = central(lambda q: linear.growth_rate(P * q.A_piston, rpm, q), p, "A_piston")
    assert s.derivatives["A_piston"] == pytest.approx(g, rel=1e-5) and abs(g) > 0.1
    assert S.at_point(P * p.A_piston, rpm, p).derivatives["A_piston"] == 0.0
    assert s.elasticities["critical_pressure"]["A_piston"] == pytest.approx(
        s.elasticities["critical_force"]["A_piston"] - 1.0)


def test_sensitivity_verb_writes_the_issue_keys_ranked(tmp_path):
    out = tmp_path / "s"
    rc = main(["sensitivity", "--forces", "600,900", "--speeds", "30,120", "--set", "m2=0.4",
               "--output-dir", str(out)])
    assert rc == 0
    data = json.loads((out / "sensitivity.json").read_text())
    assert {"point", "growth_rate", "critical_force", "critical_speed", "derivatives",
            "elasticities"} <= set(data)
    assert set(data["derivatives"]["growth_rate"]) == set(S.NAMES)
    assert set(data["elasticities"]) == {"critical_force", "critical_speed"}
    assert all(set(v) == set(S.NAMES) for v in data["elasticities"].values())
    # the point is the envelope's least stable one
    worst = max(((f, v) for f in (600.0, 900.0) for v in (30.0, 120.0)),
                key=lambda fv: linear.growth_rate(fv[0], fv[1], DEFAULT.with_values(m2=0.4)))
    assert (data["point"]["force"], data["point"]["rpm"]) == worst
    # the largest effect of each parameter over the four points
    pts = [S.at_point(f, v, DEFAULT.with_values(m2=0.4)) for f in (600.0, 900.0) for v in (30.0, 120.0)]
    for name in ("c6", "k2", "delta_mu"):
        vals = [q.elasticities["critical_force"][name] for q in pts]
        assert data["worst_over_envelope"]["critical_force"][name] == pytest.approx(
            max(vals, key=abs), rel=1e-12)
    with open(out / "sensitivity.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    e = [abs(float(r["elasticity_critical_force[1]"])) for r in rows]
    assert e == sorted(e, reverse=True) and len(rows) == len(S.NAMES)
    assert (out / "tornado.png").stat().st_size > 10_000


def test_sensitivity_refuses_a_disc_speed_of_zero(tmp_path, capsys):
    assert main(["sensitivity", "--rpm", "0", "--output-dir", str(tmp_path / "s")]) == 2
    assert "disc speed > 0" in capsys.readouterr().err


def test_report_has_a_cheap_sensitivity_section_for_the_paper_brake():
    import time

    from harness.commands.report import sensitivity_lines

    t0 = time.perf_counter()
    text = "\n".join(sensitivity_lines(DEFAULT))
    assert time.perf_counter() - t0 < 10.0
    s = S.at_point(1000.0, 150.0, DEFAULT)
    assert f"{s.critical_force:.1f} N" in text and f"{s.critical_speed:.1f} rpm" in text
    rows = [line for line in text.splitlines() if line.startswith("| `")]
    top = s.ranked("critical_force")[:len(rows)]
    assert [r.split("`")[1] for r in rows] == top and len(rows) >= 5
    assert f"{s.elasticities['critical_force'][top[0]]:.3g}" in rows[0]
