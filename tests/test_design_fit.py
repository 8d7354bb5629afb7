"""The friction fit's statistics against independent computations (issue 23 s.7).

Each statistic of ``harness.analysis.friction_fit`` (weighted R², weighted RMS, residuals,
covariance and standard errors, correlation, condition number, warnings, confidence band) is
checked against numpy/scipy on the same data: scipy.optimize.curve_fit's covariance with
sigma = 1/sqrt(w), numpy's weighted average, eigenvalues for the condition number. The data
checks are held to their documented definitions, boundaries included. FMU-free and fast: the
mutation suite (benchmarks/mutation_score.py --suite design) runs them once per mutant.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import curve_fit
from scipy.stats import t as student

from discbrake7dof.physics import DEFAULT, stribeck_mu

from harness.analysis import friction_fit as ff
from harness.errors import UsageError

RAD_PER_RPM = 2.0 * math.pi / 60.0


def _law(v, mu_c, delta_mu, omega_s):
    return mu_c + delta_mu * np.exp(-(np.abs(v) / omega_s))


def _weighted_data(n=120, seed=11, noise=0.006):
    """The paper's curve with noise and weights 1..4 that vary over the speeds."""
    rng = np.random.default_rng(seed)
    d = ff.sample_paper_curve(n=n, noise=noise, seed=seed, p=DEFAULT)
    w = rng.integers(1, 5, n).astype(float)
    w[: n // 3] *= 3.0  # the slow points weigh more: weighted and plain means differ
    return ff.FrictionData(d.speed, d.mu, w, "rpm", DEFAULT.R_E, "")


@pytest.fixture  # per test, not per module: mutmut maps each mutant to the tests that run it
def weighted_fit():
    data = _weighted_data()
    return data, ff.fit_stribeck(data, {"delta": 1.0})


def test_weighted_r2_uses_the_weighted_mean(weighted_fit):
    data, fit = weighted_fit
    mu, w = data.mu, data.weight
    res = mu - _law(data.speed, *(fit.parameters[n] for n in ("mu_c", "delta_mu", "omega_s")))
    mean_w = np.average(mu, weights=w)
    r2 = 1.0 - np.sum(w * res ** 2) / np.sum(w * (mu - mean_w) ** 2)
    assert fit.r2 == pytest.approx(r2, rel=1e-9)
    # the plain mean gives another number: the test tells them apart
    r2_plain = 1.0 - np.sum(w * res ** 2) / np.sum(w * (mu - mu.mean()) ** 2)
    assert abs(r2 - r2_plain) > 1e-3
    # and the weighted RMS residual
    assert fit.rmse == pytest.approx(math.sqrt(np.sum(w * res ** 2) / np.sum(w)), rel=1e-9)
    assert fit.residuals == pytest.approx(res, abs=1e-12)


@pytest.mark.parametrize("mu0", [0.35, 0.4123456789, 0.1, 0.6])
def test_a_constant_mu_fit_of_constant_data_explains_all_of_it(mu0):
    """Constant data, delta_mu fixed at 0: the fit is their mean and R² is 1, whatever the value
    (it was 1, 0 or -3 by the rounding of the mean alone: 0.35 gave -3)."""
    v = np.linspace(0.5, 40.0, 25)
    w = np.r_[np.ones(12), 3.0 * np.ones(13)]
    data = ff.FrictionData(v, np.full(v.size, mu0), w, "slip", DEFAULT.R_E, "")
    fit = ff.fit_stribeck(data, {"delta_mu": 0.0, "omega_s": 1.0, "delta": 1.0})
    assert fit.parameters["mu_c"] == pytest.approx(mu0, rel=1e-14)
    assert fit.r2 == 1.0
    # constant data the fit does not reproduce explain nothing; spread data keep the formula
    assert ff.r_squared(data.mu, np.full(v.size, 0.01), w) == 0.0
    spread = np.full(v.size, mu0) + 1e-6 * np.sin(v)
    res = 0.5e-6 * np.sin(v)
    mean = np.average(spread, weights=w)
    assert ff.r_squared(spread, res, w) == pytest.approx(
        1.0 - np.sum(w * res ** 2) / np.sum(w * (spread - mean) ** 2), rel=1e-9)


def test_unweighted_fit_r2_and_rmse_are_the_textbook_ones():
    data = ff.sample_paper_curve(n=150, noise=0.005, seed=2, p=DEFAULT)
    fit = ff.fit_stribeck(data, {"delta": 1.0})
    res = data.mu - fit.predict(data.speed)
    ss_tot = np.sum((data.mu - data.mu.mean()) ** 2)
    assert fit.r2 == pytest.approx(1 - np.sum(res ** 2) / ss_tot, rel=1e-9)
    assert fit.rmse == pytest.approx(np.sqrt(np.mean(res ** 2)), rel=1e-9)
    assert fit.n_points == 150 and fit.dof == 147 and fit.nfev > 0


def test_covariance_and_standard_errors_are_curve_fit_s(weighted_fit):
    data, fit = weighted_fit
    p0 = [fit.parameters[n] for n in ("mu_c", "delta_mu", "omega_s")]
    popt, pcov = curve_fit(_law, data.speed, data.mu, p0=p0, sigma=1.0 / np.sqrt(data.weight),
                           absolute_sigma=False)
    assert popt == pytest.approx(p0, rel=1e-6)
    assert fit.covariance == pytest.approx(pcov, rel=1e-4)
    for i, n in enumerate(("mu_c", "delta_mu", "omega_s")):
        assert fit.std_errors[n] == pytest.approx(math.sqrt(pcov[i, i]), rel=1e-4)
    assert fit.std_errors["delta"] == 0.0
    assert fit.free == ["mu_c", "delta_mu", "omega_s"]
    assert fit.fixed == {"delta": 1.0} and fit.parameters["delta"] == 1.0


def test_correlation_and_condition_number_from_the_covariance(weighted_fit):
    _, fit = weighted_fit
    c = fit.covariance
    d = np.sqrt(np.diag(c))
    corr = c / d[:, None] / d[None, :]
    assert fit.correlation == pytest.approx(corr, rel=1e-12)
    assert np.diag(fit.correlation) == pytest.approx(np.ones(3), rel=1e-12)
    eig = np.linalg.eigvalsh(corr)
    assert fit.condition_number == pytest.approx(eig.max() / eig.min(), rel=1e-8)
    assert isinstance(fit.condition_number, float)


def _fit_with(cov, free, params=None, se=None):
    params = dict(params or {n: getattr(DEFAULT, n) for n in ff.NAMES})
    se = dict(se or {n: 0.01 for n in ff.NAMES})
    data = ff.sample_paper_curve(n=10, p=DEFAULT)
    return ff.FrictionFit(params, se, list(free), {}, np.asarray(cov, dtype=float), 10, 0.0, 1.0,
                          np.zeros(10), data)


def test_correlation_of_a_zero_variance_is_finite():
    fit = _fit_with([[0.0, 0.0], [0.0, 4.0]], ["mu_c", "delta_mu"])
    assert np.all(np.isfinite(fit.correlation))
    assert fit.correlation[1, 1] == pytest.approx(1.0)


@pytest.mark.parametrize("r, words", [(0.99, "difference-like"), (-0.99, "sum-like")])
def test_a_correlated_pair_is_named_with_its_sign(r, words):
    fit = _fit_with([[1.0, r * 2.0], [r * 2.0, 4.0]], ["mu_c", "omega_s"])
    (w,) = fit.warnings()
    assert w.startswith("mu_c and omega_s are correlated") and words in w
    assert f"{r:+.3f}" in w


def test_correlation_at_the_limit_is_not_a_warning():
    limit = ff.CORRELATED
    below = _fit_with([[1.0, 0.97], [0.97, 1.0]], ["mu_c", "omega_s"])
    assert below.warnings() == []
    at = _fit_with([[1.0, limit], [limit, 1.0]], ["mu_c", "omega_s"])
    assert at.warnings() == []
    above = _fit_with([[1.0, -0.981], [-0.981, 1.0]], ["mu_c", "omega_s"])
    assert len(above.warnings()) == 1
    # every pair is looked at, not only the first: three parameters, only (1, 2) correlated
    three = _fit_with([[1.0, 0.0, 0.0], [0.0, 1.0, 0.99], [0.0, 0.99, 1.0]],
                      ["mu_c", "delta_mu", "omega_s"])
    (w,) = three.warnings()
    assert w.startswith("delta_mu and omega_s")


def test_delta_warnings():
    free = ["mu_c", "delta"]
    cov = np.eye(2)
    p = {n: getattr(DEFAULT, n) for n in ff.NAMES}
    low = _fit_with(cov, free, {**p, "delta": 0.8}, {n: 0.01 for n in ff.NAMES})
    (w,) = low.warnings()
    assert w.startswith("delta = 0.8 < 1")
    one = _fit_with(cov, free, {**p, "delta": 1.0}, {n: 0.01 for n in ff.NAMES})
    assert one.warnings() == []
    # poorly determined: a standard error above half the value; exactly half is not
    poor = _fit_with(cov, free, {**p, "delta": 1.5}, {**{n: 0.01 for n in ff.NAMES}, "delta": 0.76})
    (w,) = poor.warnings()
    assert w.startswith("delta = 1.5 is poorly determined") and "0.76" in w
    half = _fit_with(cov, free, {**p, "delta": 1.5}, {**{n: 0.01 for n in ff.NAMES}, "delta": 0.75})
    assert half.warnings() == []
    nan = _fit_with(cov, free, {**p, "delta": 1.5}, {**{n: 0.01 for n in ff.NAMES}, "delta": math.nan})
    assert len(nan.warnings()) == 1
    # delta fixed: nothing said about it
    fixed = _fit_with(cov, ["mu_c", "omega_s"], {**p, "delta": 0.8})
    assert fixed.warnings() == []


@pytest.mark.parametrize("level", [0.95, 0.68])
def test_band_is_the_delta_method_with_student_t(weighted_fit, level):
    data, fit = weighted_fit
    v = np.array([0.0, 5.0, 25.0, 60.0])
    lo, hi = fit.band(v, level)
    h = 1e-6
    g = np.empty((v.size, 3))
    for j, n in enumerate(("mu_c", "delta_mu", "omega_s")):
        up, dn = dict(fit.parameters), dict(fit.parameters)
        up[n] += h * up[n]
        dn[n] -= h * dn[n]
        g[:, j] = (ff.stribeck(v, up) - ff.stribeck(v, dn)) / (2 * h * fit.parameters[n])
    se = np.sqrt(np.einsum("ij,jk,ik->i", g, fit.covariance, g))
    q = student.ppf(0.5 + level / 2, data.mu.size - 3)
    mid = _law(v, *(fit.parameters[n] for n in ("mu_c", "delta_mu", "omega_s")))
    assert lo == pytest.approx(mid - q * se, rel=1e-6)
    assert hi == pytest.approx(mid + q * se, rel=1e-6)


def test_stribeck_and_gradient_at_zero_and_negative_speeds():
    p = {"mu_c": 0.3, "delta_mu": 0.1, "omega_s": 20.0, "delta": 1.6}
    v = np.array([-30.0, 0.0, 10.0, 30.0])
    expect = [stribeck_mu(abs(x), DEFAULT.with_values(**p)) for x in v]
    assert ff.stribeck(v, p) == pytest.approx(expect, rel=1e-14)
    g = ff.gradient(v, p, ff.NAMES)
    assert g.shape == (4, 4)
    assert g[1] == pytest.approx([1.0, 1.0, 0.0, 0.0], abs=0)  # at v = 0: e = 1, s = 0
    assert g[0] == pytest.approx(g[3], rel=1e-14)                # |v|
    # a subset in the order asked for
    sub = ff.gradient(v, p, ["omega_s", "mu_c"])
    assert sub[:, 0] == pytest.approx(g[:, 2]) and sub[:, 1] == pytest.approx(g[:, 0])
    s = 30.0 / 20.0
    e = math.exp(-s ** 1.6)
    assert g[3, 2] == pytest.approx(0.1 * e * 1.6 * s ** 1.6 / 20.0, rel=1e-12)
    assert g[3, 3] == pytest.approx(-0.1 * e * s ** 1.6 * math.log(s), rel=1e-12)
    # below the Stribeck speed (s < 1) the log is negative
    s = 10.0 / 20.0
    e = math.exp(-s ** 1.6)
    assert g[2, 3] == pytest.approx(-0.1 * e * s ** 1.6 * math.log(s), rel=1e-12) and g[2, 3] > 0


def test_linear_start_is_weighted_least_squares_clipped():
    v = np.linspace(0.0, 50.0, 30)
    e = np.exp(-v / 25.0)
    w = np.linspace(1.0, 3.0, 30)
    mu = 0.3 + 0.12 * e + 0.01 * np.sin(v)
    A = np.column_stack([np.ones_like(v), e])
    W = np.diag(w)
    a, b = np.linalg.solve(A.T @ W @ A, A.T @ W @ mu)
    mc, dm = ff._linear_start(v, mu, w, 25.0, 1.0)
    assert (mc, dm) == pytest.approx((a, b), rel=1e-10)
    # a negative intercept or amplitude is clipped to 0 and 1e-6
    assert ff._linear_start(v, -0.1 + 0.0 * e, w, 25.0, 1.0)[0] == 0.0
    assert ff._linear_start(v, 0.4 - 0.1 * e, w, 25.0, 1.0)[1] == 1e-6
    # the exponent is used: delta = 2
    mc2, dm2 = ff._linear_start(v, 0.3 + 0.12 * np.exp(-(v / 25.0) ** 2), w, 25.0, 2.0)
    assert (mc2, dm2) == pytest.approx((0.3, 0.12), rel=1e-10)


def _data(v, mu, w=None, source=""):
    v, mu = np.asarray(v, float), np.asarray(mu, float)
    return ff.FrictionData(v, mu, np.ones_like(v) if w is None else np.asarray(w, float), "rpm",
                           DEFAULT.R_E, source)


@pytest.mark.parametrize("field, bad, message", [
    ("mu", math.nan, "mu is not finite"), ("speed", math.inf, "speed is not finite"),
    ("weight", math.nan, "weight is not finite"), ("mu", 0.0, "mu = 0: a friction coefficient"),
    ("mu", -0.2, "must be > 0"), ("speed", -1.0, "negative speed -1 rad/s"),
    ("weight", 0.0, "weight 0 must be > 0"), ("weight", -2.0, "weight -2 must be > 0")])
def test_check_data_names_the_row(field, bad, message):
    arrays = {"speed": [0.0, 1.0, 2.0, 3.0], "mu": [0.5, 0.45, 0.42, 0.41], "weight": [1.0] * 4}
    arrays[field][2] = bad
    d = _data(arrays["speed"], arrays["mu"], arrays["weight"], source="f.csv")
    with pytest.raises(UsageError) as e:
        ff.check_data(d)
    assert str(e.value).startswith("f.csv: row 3: ") and message in str(e.value)
    plain = _data(arrays["speed"], arrays["mu"], arrays["weight"])
    with pytest.raises(UsageError) as e:
        ff.check_data(plain)
    assert str(e.value).startswith("row 3: ")


def test_check_data_accepts_zero_speed_and_returns_the_data():
    d = _data([0.0, 1.0], [0.5, 0.4], [0.5, 2.0])
    assert ff.check_data(d) is d


def test_check_drop_splits_at_the_median_distinct_speed():
    """Lower half of the distinct speeds (v < u[len(u)//2]) against the rest, weighted."""
    ff.check_drop(_data([0, 1, 2, 3], [0.5, 0.5, 0.45, 0.4]))
    with pytest.raises(UsageError, match="no Stribeck drop") as e:
        ff.check_drop(_data([0, 1, 2, 3], [0.5, 0.5, 0.6, 0.4], source="m.csv"))
    msg = str(e.value)
    assert msg.startswith("m.csv: ")
    # the split speed in rpm, and both means
    assert f"below {2.0 / RAD_PER_RPM:.4g} rpm (0.5)" in msg and "(0.5)" in msg
    # weights decide: the same speeds and mu, the high point weighted down
    ff.check_drop(_data([0, 1, 2, 3], [0.5, 0.5, 0.6, 0.3], [1, 1, 1, 1]))
    with pytest.raises(UsageError):
        ff.check_drop(_data([0, 1, 2, 3], [0.5, 0.5, 0.6, 0.45], [1, 1, 1, 1]))
    ff.check_drop(_data([0, 1, 2, 3], [0.5, 0.5, 0.6, 0.45], [1, 1, 0.1, 3]))
    with pytest.raises(UsageError):  # weighted the other way round
        ff.check_drop(_data([0, 1, 2, 3], [0.5, 0.5, 0.6, 0.45], [3, 0.1, 1, 1]))
    # duplicated speeds count once in the split: u = [0, 1, 2], split at 1
    ff.check_drop(_data([0, 0, 0, 1, 2], [0.5, 0.5, 0.5, 0.45, 0.45]))
    with pytest.raises(UsageError):
        ff.check_drop(_data([0, 0, 0, 1, 2], [0.45, 0.45, 0.45, 0.5, 0.4]))


@pytest.mark.parametrize("fix, message", [
    ({"mu": 1.0}, "--fix mu: not a Stribeck parameter"),
    ({"omega_s": 0.0}, "--fix omega_s=0: outside"), ({"delta": 0.0}, "--fix delta=0: outside"),
    ({"delta": 25.0}, "--fix delta=25: outside the law's range (0.05 .. 20)"),
    ({"mu_c": -0.1}, "--fix mu_c=-0.1"), ({"delta_mu": math.nan}, "--fix delta_mu=nan"),
    ({"delta": 0.04}, "--fix delta=0.04"), ({"mu_c": math.inf}, "--fix mu_c=inf"),
    ({n: 1.0 for n in ff.NAMES}, "every Stribeck parameter is fixed")])
def test_fix_is_checked(fix, message):
    with pytest.raises(UsageError) as e:
        ff.fit_stribeck(ff.sample_paper_curve(n=40, noise=0.004, p=DEFAULT), fix)
    assert message in str(e.value)


def test_fix_at_the_bounds_of_the_law_is_accepted():
    data = ff.sample_paper_curve(n=60, noise=0.004, seed=3, p=DEFAULT)
    fit = ff.fit_stribeck(data, {"delta": 20.0, "delta_mu": 0.0, "omega_s": 20.0})
    assert fit.free == ["mu_c"] and fit.parameters["delta"] == 20.0
    fit = ff.fit_stribeck(data, {"delta": 0.05, "mu_c": 0.0, "omega_s": 30.0})
    assert fit.free == ["delta_mu"] and fit.parameters["delta"] == 0.05


def test_counts_of_points_and_speeds():
    good = ff.sample_paper_curve(n=400, noise=0.0, p=DEFAULT)
    pick = [0, 100, 200, 399]
    four = _data(good.speed[pick], good.mu[pick], source="s.csv")
    with pytest.raises(UsageError, match=r"^s\.csv: 4 points for 4 free parameters .*need at least 5"):
        ff.fit_stribeck(four)
    # n = k + 1 is enough
    fit = ff.fit_stribeck(_data(good.speed[pick[:3] + [300, 399]], good.mu[pick[:3] + [300, 399]]),
                          {"delta": 1.0, "omega_s": DEFAULT.omega_s})
    assert fit.free == ["mu_c", "delta_mu"]
    with pytest.raises(UsageError, match=r"all 6 points are at the same speed \(5 rad/s\)"):
        ff.fit_stribeck(_data([5.0] * 6, [0.4] * 6), {"delta": 1.0})
    with pytest.raises(UsageError, match="only 2 distinct speeds for 3 free parameters"):
        ff.fit_stribeck(_data([0, 0, 0, 30, 30, 30], [0.5] * 3 + [0.4] * 3), {"delta": 1.0})
    # as many distinct speeds as free parameters is enough
    v = np.repeat([0.0, 15.0, 40.0], 3)
    fit = ff.fit_stribeck(_data(v, ff.stribeck(v, {n: getattr(DEFAULT, n) for n in ff.NAMES})),
                          {"delta": 1.0})
    assert fit.parameters["omega_s"] == pytest.approx(DEFAULT.omega_s, rel=1e-6)


def test_no_drop_is_checked_only_when_delta_mu_is_free():
    v = np.linspace(0.0, 40.0, 20)
    rising = 0.3 + 0.001 * v
    with pytest.raises(UsageError, match="no Stribeck drop"):
        ff.fit_stribeck(_data(v, rising), {"delta": 1.0})
    fit = ff.fit_stribeck(_data(v, np.full(20, 0.35) + 0.001 * np.sin(v)),
                          {"delta_mu": 0.0, "delta": 1.0, "omega_s": 10.0})
    assert fit.parameters["mu_c"] == pytest.approx(0.35, abs=1e-3)


def test_a_fit_on_a_bound_is_refused():
    """mu_c is driven to its bound 0 by data whose level is below the drop's reach."""
    v = np.linspace(0.0, 60.0, 40)
    mu = 0.5 * np.exp(-v / 20.0) + 1e-4  # mu_c would be 1e-4, but delta_mu fixed makes it negative
    with pytest.raises(UsageError, match=r"the fit ends on the bound of mu_c \(mu_c = "):
        ff.fit_stribeck(_data(v, mu, source="b.csv"), {"delta": 1.0, "delta_mu": 0.6,
                                                       "omega_s": 20.0})


def test_parse_fix():
    assert ff.parse_fix([("delta", "1"), ("omega_s", "27.5")]) == {"delta": 1.0, "omega_s": 27.5}
    assert ff.parse_fix(None) == {} and ff.parse_fix([]) == {}
    with pytest.raises(UsageError, match="--fix delta is given twice"):
        ff.parse_fix([("delta", "1"), ("delta", "2")])


def test_sample_paper_curve():
    p = DEFAULT.with_values(mu_c=0.3, delta_mu=0.1, omega_s=20.0, delta=1.6)
    d = ff.sample_paper_curve(n=500, noise=0.0, seed=4, max_rpm=300.0, p=p)
    assert d.speed.size == 500 and np.all(np.diff(d.speed) >= 0)
    assert d.speed.min() >= 0 and d.speed.max() <= 300.0 * RAD_PER_RPM
    assert d.speed.max() > 0.95 * 300.0 * RAD_PER_RPM
    assert d.mu == pytest.approx([stribeck_mu(v, p) for v in d.speed], rel=1e-13)
    assert np.all(d.weight == 1.0) and d.R_E == p.R_E and d.speed_column == "rpm"
    noisy = ff.sample_paper_curve(n=4000, noise=0.01, seed=4, p=p)
    clean = np.array([stribeck_mu(v, p) for v in noisy.speed])
    assert np.std(noisy.mu - clean) == pytest.approx(0.01, rel=0.05)
    again = ff.sample_paper_curve(n=4000, noise=0.01, seed=4, p=p)
    assert np.array_equal(again.mu, noisy.mu)
    assert not np.array_equal(ff.sample_paper_curve(n=4000, noise=0.01, seed=5, p=p).speed, noisy.speed)


def _csv(path, header, rows):
    path.write_text(",".join(header) + "\n" + "\n".join(",".join(map(str, r)) for r in rows) + "\n")
    return path


def test_an_rpm_column_is_rpm_not_si(tmp_path):
    rpm = [0.0, 60.0, 120.0, 300.0]
    d = ff.read_friction_csv(_csv(tmp_path / "a.csv", ["rpm", "mu"], zip(rpm, [0.5, 0.45, 0.42, 0.4])),
                             DEFAULT)
    assert d.speed == pytest.approx([r * RAD_PER_RPM for r in rpm], rel=1e-14)
    assert d.speed_column == "rpm" and d.R_E == DEFAULT.R_E and d.source.endswith("a.csv")
    assert d.weight == pytest.approx([1.0] * 4) and d.mu == pytest.approx([0.5, 0.45, 0.42, 0.4])
    # a header that says rad/s is taken at its word
    s = ff.read_friction_csv(_csv(tmp_path / "b.csv", ["rpm[rad/s]", "mu"], zip(rpm, [0.5] * 4)), DEFAULT)
    assert s.speed == pytest.approx(rpm)
    # the alias disc_speed is the rpm column
    a = ff.read_friction_csv(_csv(tmp_path / "c.csv", ["disc_speed", "mu"], zip(rpm, [0.5] * 4)), DEFAULT)
    assert a.speed_column == "rpm"


def test_a_slip_column_is_m_per_s_at_R_E(tmp_path):
    p = DEFAULT.with_values(R_E=0.125)
    slip = [0.0, 0.5, 1.25]
    d = ff.read_friction_csv(_csv(tmp_path / "s.csv", ["slip", "mu", "weight"],
                                  zip(slip, [0.5, 0.45, 0.4], [1, 2, 3])), p)
    assert d.speed == pytest.approx([s / 0.125 for s in slip], rel=1e-14)
    assert d.speed_column == "slip" and d.R_E == 0.125
    assert d.weight == pytest.approx([1.0, 2.0, 3.0])
    alias = ff.read_friction_csv(_csv(tmp_path / "t.csv", ["slip_speed", "mu"], zip(slip, [0.5] * 3)), p)
    assert alias.speed == pytest.approx([s / 0.125 for s in slip])


def test_read_friction_csv_checks_the_data_with_the_file_line(tmp_path):
    path = _csv(tmp_path / "bad.csv", ["rpm", "mu"], [(0, 0.5), (10, 0.4), (20, 0)])
    with pytest.raises(UsageError, match=r"bad\.csv, line 4: mu = 0: a friction"):
        ff.read_friction_csv(path, DEFAULT)


# --------------------------------------------------------------------------- against the mutants' survivors

def test_check_data_messages_are_exact():
    d = _data([0.0, 1.0], [0.5, 0.0], source="f.csv")
    with pytest.raises(UsageError) as e:
        ff.check_data(d)
    assert str(e.value) == "f.csv: row 2: mu = 0: a friction coefficient must be > 0"
    d = _data([0.0, 1.0], [0.5, 0.4], [1.0, 0.0])
    with pytest.raises(UsageError) as e:
        ff.check_data(d)
    assert str(e.value) == ("row 2: weight 0 must be > 0 (leave a point out rather than weighting "
                            "it 0)")
    d = _data([0.0, -2.0], [0.5, 0.4])
    with pytest.raises(UsageError) as e:
        ff.check_data(d)
    assert str(e.value) == ("row 2: negative speed -2 rad/s: give the slip speed's magnitude (the "
                            "law depends on |v|)")
    d = _data([0.0, 1.0], [0.5, math.nan])
    with pytest.raises(UsageError) as e:
        ff.check_data(d)
    assert str(e.value) == "row 2: mu is not finite (nan)"


def test_band_with_one_degree_of_freedom():
    """n = k + 1: Student's t with one degree of freedom (12.7 at 95 %)."""
    v = np.array([0.0, 10.0, 40.0])
    mu = np.array([0.45, 0.36, 0.3])
    fit = ff.fit_stribeck(_data(v, mu + np.array([0.0, 0.004, 0.0])),
                          {"omega_s": 15.0, "delta": 1.0})
    assert fit.dof == 1
    lo, hi = fit.band(v)
    g = ff.gradient(v, fit.parameters, fit.free)
    se = np.sqrt(np.einsum("ij,jk,ik->i", g, fit.covariance, g))
    assert (hi - lo) / 2 == pytest.approx(student.ppf(0.975, 1) * se, rel=1e-9)


def test_more_messages_are_exact():
    with pytest.raises(UsageError) as e:
        ff.check_drop(_data([0, 1, 2, 3], [0.5, 0.5, 0.6, 0.4]))
    assert str(e.value).endswith("and the law mu_c + delta_mu exp(-(v/omega_s)^delta) can only "
                                 "fall with speed")
    assert str(e.value).startswith("the data show no Stribeck drop")
    with pytest.raises(UsageError) as e:
        ff.fit_stribeck(_data([5.0] * 6, [0.4] * 6), {"delta": 1.0})
    assert str(e.value) == ("all 6 points are at the same speed (5 rad/s): the Stribeck law needs "
                            "measurements over a range of speeds")
    v = np.linspace(0.0, 60.0, 40)
    with pytest.raises(UsageError) as e:
        ff.fit_stribeck(_data(v, 0.5 * np.exp(-v / 20.0) + 1e-4), {"delta": 1.0, "delta_mu": 0.6,
                                                                    "omega_s": 20.0})
    assert str(e.value).endswith("): the data show no Stribeck drop of friction with speed that "
                                 "these parameters could describe")


def test_the_fit_keeps_its_data(weighted_fit):
    data, fit = weighted_fit
    assert fit.data is data
