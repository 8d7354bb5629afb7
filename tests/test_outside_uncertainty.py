"""Fast unit tests of harness/analysis/uncertainty.py (Monte Carlo of the Stribeck fit's
uncertainty: spread specs, covariance files, seeded draws, the batched y-block shortcut,
the Wilson interval, sensitivities, the Monte Carlo result and the time-domain check items).

This is the fast tier of the `outside` mutation suite (benchmarks/mutation_score.py
--suite outside): no FMU is built or run; the linear path runs with small sample counts
on the 'serial' scheduler, the FMU runner of the confirmation is a stub. Expected numbers
come from the paper's formulas (eqs. 10-12), from harness.analysis.linear's full 14x14
spectrum, from a textbook Wilson formula or from a second draw with the same seed.
"""
from __future__ import annotations

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

from discbrake7dof import physics
from discbrake7dof.physics import DEFAULT, FIT_STANDARD_ERROR as SE, RPM
from harness.analysis import linear
from harness.analysis import uncertainty as unc
from harness.analysis.boundary import critical_force
from harness.errors import UsageError

FIT = ("mu_c", "delta_mu", "omega_s")


def _mc(n=12, seed=3, **kw):
    kw.setdefault("scheduler", "serial")
    kw.setdefault("base", DEFAULT)
    kw.setdefault("speeds", [25.0, 150.0])
    kw.setdefault("forces", [400.0, 500.0, 800.0])
    return unc.monte_carlo(n, seed, **kw)


def _n1_by_hand(rpm, p):
    """dFf/dy' per newton for delta = 1 (eqs. 10-12): Delta mu exp(-v/omega_s)/(omega_s R_E)."""
    return p.delta_mu * math.exp(-rpm * RPM / p.omega_s) / (p.omega_s * p.R_E)


# --------------------------------------------------------------------------- parse_spread

def test_default_spread_is_one_standard_error_of_each_varied_parameter():
    """Guards against a default other than 1 se, or sds for parameters not varied."""
    assert unc.parse_spread(None) == {n: SE[n] for n in FIT}
    assert unc.parse_spread([]) == {n: SE[n] for n in FIT}
    assert unc.parse_spread(None, vary=("omega_s",)) == {"omega_s": SE["omega_s"]}
    assert unc.FIT_PARAMETERS == FIT


def test_spread_units_se_abs_rpm_scale_as_documented():
    """se multiplies the standard error, abs is SI, rpm converts to rad/s (2 pi / 60)."""
    sd = unc.parse_spread("omega_s=15rpm")
    assert sd["omega_s"] == pytest.approx(15 * 2 * math.pi / 60, rel=1e-15)
    assert sd["mu_c"] == SE["mu_c"] and sd["delta_mu"] == SE["delta_mu"]
    assert unc.parse_spread("delta_mu=0.004abs")["delta_mu"] == 0.004
    assert unc.parse_spread("omega_s=2abs")["omega_s"] == 2.0
    assert unc.parse_spread("mu_c=3se")["mu_c"] == pytest.approx(3 * 0.00278, rel=1e-15)
    assert unc.parse_spread("mu_c=3")["mu_c"] == pytest.approx(3 * 0.00278, rel=1e-15)
    assert unc.parse_spread("2")["omega_s"] == pytest.approx(2 * 10.03653 * RPM, rel=1e-15)
    # a bare value in absolute units applies to every varied parameter
    assert unc.parse_spread("0.5abs") == {n: 0.5 for n in FIT}


def test_spread_specs_combine_with_commas_and_later_ones_override():
    """Later specs win; empty parts and spaces are skipped, not misread."""
    sd = unc.parse_spread(["2", "mu_c=0.01abs", " delta_mu = 4 se ,, omega_s=1rpm "])
    assert sd == {"mu_c": 0.01, "delta_mu": pytest.approx(4 * SE["delta_mu"]),
                  "omega_s": pytest.approx(RPM)}
    assert unc.parse_spread("mu_c=0.01abs,1") == {n: pytest.approx(SE[n]) for n in FIT}
    assert unc.parse_spread(",") == {n: SE[n] for n in FIT}
    assert unc.parse_spread("0") == {n: 0.0 for n in FIT}


def test_spread_uses_the_standard_errors_it_is_given():
    """The standard_error mapping is the one scaled, not the paper's."""
    se = {"mu_c": 1.0, "delta_mu": 2.0, "omega_s": 3.0}
    assert unc.parse_spread(None, standard_error=se) == se
    assert unc.parse_spread("2", standard_error=se) == {"mu_c": 2.0, "delta_mu": 4.0,
                                                        "omega_s": 6.0}


@pytest.mark.parametrize("vary, message", [
    ((), "nothing to vary: give at least one of mu_c, delta_mu, omega_s"),
    (("mu_c", "k2"), "cannot vary 'k2': choose from mu_c, delta_mu, omega_s"),
    (("mu_c", "mu_c"), "a parameter is listed twice in vary=mu_c,mu_c"),
])
def test_bad_vary_lists_are_refused(vary, message):
    """An empty, unknown or repeated vary list is a usage error with its reason."""
    with pytest.raises(UsageError) as e:
        unc.parse_spread(None, vary=vary)
    assert str(e.value) == message


@pytest.mark.parametrize("spec, message", [
    ("two", "cannot read spread 'two': use [NAME=]VALUE[se|abs|rpm], e.g. 2, omega_s=15rpm, "
            "delta_mu=0.004abs"),
    ("1e", "cannot read spread value '1e' in '1e'"),
    ("-1", "spread must be a finite number >= 0, got '-1'"),
    (" inf ", "spread must be a finite number >= 0, got 'inf'"),
    ("nan", "spread must be a finite number >= 0, got 'nan'"),
    ("k2=1", "unknown parameter 'k2' in spread 'k2=1': choose from mu_c, delta_mu, omega_s"),
    ("mu_c=1rpm", "unit rpm only applies to omega_s, not 'mu_c'"),
    ("2rpm", "unit rpm only applies to omega_s, not 'mu_c'"),
])
def test_bad_spread_specs_are_refused_with_the_reason(spec, message):
    """Each malformed spec fails with its own message instead of a silently wrong sd."""
    with pytest.raises(UsageError) as e:
        unc.parse_spread(spec)
    assert str(e.value) == message


def test_spread_for_a_parameter_not_varied_is_refused():
    """A spread for a fixed parameter must not be silently dropped."""
    with pytest.raises(UsageError) as e:
        unc.parse_spread("omega_s=1", vary=("mu_c", "delta_mu"))
    assert str(e.value) == "spread given for 'omega_s', which is not varied (vary=mu_c,delta_mu)"


# --------------------------------------------------------------------------- grid_values

def test_grid_values_default_and_given():
    """None gives the default grid; values come back as a float array."""
    g = unc.grid_values(None, (300.0, 400.0), "force")
    assert g.dtype == float and g.tolist() == [300.0, 400.0]
    assert unc.grid_values([1, 2.5], (300.0,), "force").tolist() == [1.0, 2.5]


@pytest.mark.parametrize("values, message", [
    ([], "the speed grid is empty"),
    ([1.0, 0.0], "the speed grid must hold finite values > 0, got [1.0, 0.0]"),
    ([-2.0], "the speed grid must hold finite values > 0, got [-2.0]"),
    ([math.inf], "the speed grid must hold finite values > 0, got [inf]"),
])
def test_grid_values_refuses_empty_zero_negative_or_infinite(values, message):
    """A zero speed or force (outside the model) is refused, not passed on."""
    with pytest.raises(UsageError) as e:
        unc.grid_values(values, (25.0,), "speed")
    assert str(e.value) == message


# --------------------------------------------------------------------------- read_covariance

def _write_fit(tmp_path, names, matrix, parameters, name="fit.json"):
    path = tmp_path / name
    path.write_text(json.dumps({"parameters": parameters,
                                "covariance": {"names": names, "matrix": np.asarray(matrix).tolist()}}))
    return path


def test_covariance_with_names_in_another_order_lands_in_the_right_cells(tmp_path):
    """names [omega_s, delta, delta_mu, mu_c]: every entry must go to its own pair of
    FIT_PARAMETERS, not to the file's positions (the once-wrong sub-matrix)."""
    names = ["omega_s", "delta", "delta_mu", "mu_c"]
    # entries encode their pair: variance of a = 10*code(a); covariance a,b = code(a)+code(b)
    code = {"mu_c": 1.0, "delta_mu": 2.0, "omega_s": 4.0, "delta": 8.0}
    m = np.array([[10 * code[a] if a == b else (code[a] + code[b]) / 100 for b in names]
                  for a in names])
    path = _write_fit(tmp_path, names, m, {"mu_c": 0.3, "delta_mu": 0.1, "omega_s": 20.0,
                                           "delta": 1.1})
    values, cov, kept = unc.read_covariance(path)
    assert kept == FIT
    # the fitted delta is a value of the fit too (it was dropped: the brake kept its own)
    assert values == {"mu_c": 0.3, "delta_mu": 0.1, "omega_s": 20.0, "delta": 1.1}
    expected = np.array([[10.0, 0.03, 0.05], [0.03, 20.0, 0.06], [0.05, 0.06, 40.0]])
    np.testing.assert_array_equal(cov, expected)


def test_covariance_of_two_fit_parameters_leaves_the_third_at_zero(tmp_path):
    """A fit without mu_c: its row and column are 0 and only the fitted values return."""
    path = _write_fit(tmp_path, ["omega_s", "delta_mu"], [[4.0, 0.5], [0.5, 1.0]],
                      {"omega_s": 25.0})
    values, cov, kept = unc.read_covariance(str(path))
    assert kept == ("delta_mu", "omega_s")
    assert values == {"omega_s": 25.0}
    np.testing.assert_array_equal(cov, [[0, 0, 0], [0, 1.0, 0.5], [0, 0.5, 4.0]])


def test_covariance_tolerances_accept_rounding_only(tmp_path):
    """Asymmetry of 1e-12 relative and an eigenvalue of -1e-14 (rounding) are accepted."""
    m = [[1.0, 0.5 * (1 + 1e-12)], [0.5, 1.0]]
    _, cov, _ = unc.read_covariance(_write_fit(tmp_path, ["mu_c", "delta_mu"], m, {}))
    assert cov[0, 1] == 0.5 * (1 + 1e-12) and cov[1, 0] == 0.5
    # rank one [1 1; 1 1] minus 1e-14 on the diagonal: smallest eigenvalue -1e-14
    m = [[1.0 - 1e-14, 1.0], [1.0, 1.0 - 1e-14]]
    _, cov, _ = unc.read_covariance(_write_fit(tmp_path, ["mu_c", "delta_mu"], m, {}, "b.json"))
    assert cov[0, 0] == 1.0 - 1e-14
    # a small matrix is judged against an absolute floor of 1e-12 (max(1, scale))
    m = [[1e-6, 0.0], [0.0, -5e-13]]
    unc.read_covariance(_write_fit(tmp_path, ["mu_c", "delta_mu"], m, {}, "c.json"))
    # a large one relative to its scale: -1e-9 on a 1e4 matrix is rounding (1e-12 * 1e4 = 1e-8)
    m = [[1e4, 0.0], [0.0, -1e-9]]
    unc.read_covariance(_write_fit(tmp_path, ["mu_c", "delta_mu"], m, {}, "d.json"))
    m = [[1e4, 0.0], [0.0, -1e-7]]
    with pytest.raises(UsageError, match="not positive semi-definite"):
        unc.read_covariance(_write_fit(tmp_path, ["mu_c", "delta_mu"], m, {}, "e.json"))
    m = [[1.0, 0.5 * (1 + 1e-8)], [0.5, 1.0]]
    with pytest.raises(UsageError, match="not symmetric"):
        unc.read_covariance(_write_fit(tmp_path, ["mu_c", "delta_mu"], m, {}, "f.json"))


def test_covariance_of_a_parameter_outside_the_fit_is_not_checked(tmp_path):
    """Only the fit parameters' sub-matrix must be a covariance (delta's entries are dropped)."""
    m = [[1.0, 0.0, 5.0], [0.0, 1.0, -7.0], [3.0, 2.0, -1.0]]
    _, cov, kept = unc.read_covariance(_write_fit(tmp_path, ["mu_c", "delta_mu", "delta"], m, {}))
    assert kept == ("mu_c", "delta_mu")
    np.testing.assert_array_equal(cov, [[1, 0, 0], [0, 1, 0], [0, 0, 0]])


@pytest.mark.parametrize("content, message", [
    ('{"covariance": {"names": ["mu_c"], "matrix": [[1]]}}', "not a friction fit"),
    ('{"parameters": {}, "covariance": {"matrix": [[1]]}}', "not a friction fit"),
    ('{"parameters": {}, "covariance": {"names": ["mu_c"]}}', "not a friction fit"),
    ('{"parameters": {"mu_c": "x"}, "covariance": {"names": ["mu_c"], "matrix": [[1]]}}',
     "not a friction fit"),
    ('{"parameters": [], "covariance": {"names": ["mu_c"], "matrix": [[1]]}}',
     "not a friction fit"),
    ('not json', "not a friction fit"),
    ('{"parameters": {}, "covariance": {"names": ["mu_c", "delta_mu"], "matrix": [[1, 0]]}}',
     "the covariance must be a finite 2x2 matrix"),
    ('{"parameters": {}, "covariance": {"names": ["mu_c"], "matrix": [[NaN]]}}',
     "the covariance must be a finite 1x1 matrix"),
    ('{"parameters": {}, "covariance": {"names": ["delta"], "matrix": [[1]]}}',
     "the covariance holds none of mu_c, delta_mu, omega_s"),
])
def test_files_that_are_not_a_fit_covariance_are_refused(tmp_path, content, message):
    """Each broken file gives a usage error naming the file and the problem."""
    path = tmp_path / "bad.json"
    path.write_text(content)
    with pytest.raises(UsageError) as e:
        unc.read_covariance(path)
    assert str(e.value).startswith(f"{path}: ") and message in str(e.value)


def test_missing_covariance_file_is_a_usage_error(tmp_path):
    """A path that is not a file says so (a directory included)."""
    with pytest.raises(UsageError) as e:
        unc.read_covariance(tmp_path / "nope.json")
    assert str(e.value) == f"--covariance {tmp_path / 'nope.json'}: no such file"
    with pytest.raises(UsageError, match="no such file"):
        unc.read_covariance(tmp_path)


# --------------------------------------------------------------------------- draw_samples

def test_independent_draws_are_base_plus_sd_times_one_seeded_normal_array():
    """Second computation with the same seed: one (n, 3) standard normal array in
    FIT_PARAMETERS order, scaled per column; an unvaried parameter stays at the base."""
    sd = {"delta_mu": 0.002, "omega_s": 1.5}
    s = unc.draw_samples(7, 42, sd, DEFAULT)
    z = np.random.default_rng(42).standard_normal((7, 3))
    np.testing.assert_array_equal(s.values["mu_c"], np.full(7, DEFAULT.mu_c))
    np.testing.assert_array_equal(s.values["delta_mu"], DEFAULT.delta_mu + 0.002 * z[:, 1])
    np.testing.assert_array_equal(s.values["omega_s"], DEFAULT.omega_s + 1.5 * z[:, 2])
    assert (s.n, s.seed, s.sd, s.base) == (7, 42, sd, DEFAULT)
    assert s.sd is not sd
    p = s.parameters(3)
    assert p.delta_mu == DEFAULT.delta_mu + 0.002 * z[3, 1]
    assert p.omega_s == DEFAULT.omega_s + 1.5 * z[3, 2] and p.k2 == DEFAULT.k2
    assert unc.draw_samples(7.0, 42, sd, DEFAULT).n == 7


def test_correlated_draws_are_z_times_the_cholesky_factor():
    """With a covariance: values = base + z L^T (L = cholesky of the varied sub-matrix);
    the reported sd is the sqrt of the diagonal; an unvaried parameter stays fixed."""
    cov = np.array([[4e-6, -3e-6, 1e-4], [-3e-6, 9e-6, 2e-4], [1e-4, 2e-4, 1.0]])
    s = unc.draw_samples(5, 9, {n: 0.0 for n in FIT}, DEFAULT, covariance=cov)
    z = np.random.default_rng(9).standard_normal((5, 3))
    L = np.linalg.cholesky(cov)
    X = np.column_stack([s.values[n] for n in FIT])
    base = np.array([DEFAULT.mu_c, DEFAULT.delta_mu, DEFAULT.omega_s])
    np.testing.assert_allclose(X - base, z @ L.T, rtol=1e-9, atol=1e-12)
    assert s.sd == {"mu_c": pytest.approx(2e-3), "delta_mu": pytest.approx(3e-3),
                    "omega_s": pytest.approx(1.0)}
    # mu_c not varied: its row and column are dropped, the others use their own block
    s2 = unc.draw_samples(5, 9, {"delta_mu": 1.0, "omega_s": 1.0}, DEFAULT, covariance=cov)
    np.testing.assert_array_equal(s2.values["mu_c"], np.full(5, DEFAULT.mu_c))
    L2 = np.linalg.cholesky(cov[1:, 1:])
    np.testing.assert_allclose(np.column_stack([s2.values["delta_mu"] - DEFAULT.delta_mu,
                                                s2.values["omega_s"] - DEFAULT.omega_s]),
                               z[:, 1:] @ L2.T, rtol=1e-9)
    assert set(s2.sd) == {"delta_mu", "omega_s"}
    assert s2.sd["delta_mu"] == pytest.approx(3e-3) and s2.sd["omega_s"] == pytest.approx(1.0)


def test_semi_definite_covariance_is_factorized_with_a_tiny_jitter():
    """Perfectly correlated delta_mu and omega_s (rank one) still samples: the draws
    lie on the line omega_s - base = 100 (delta_mu - base) to rounding."""
    cov = np.zeros((3, 3))
    cov[1:, 1:] = np.array([[1e-6, 1e-4], [1e-4, 1e-2]])
    s = unc.draw_samples(6, 1, {"delta_mu": 1.0, "omega_s": 1.0}, DEFAULT, covariance=cov)
    d = s.values["delta_mu"] - DEFAULT.delta_mu
    # (the jitter 1e-15 * 1e-2 leaves sqrt(1e-13) ~ 3e-7 of omega_s off the line)
    np.testing.assert_allclose(s.values["omega_s"] - DEFAULT.omega_s, 100 * d, rtol=0, atol=2e-6)
    assert np.all(np.abs(d) > 0) and set(s.sd) == {"delta_mu", "omega_s"}
    # a negative rounding diagonal is reported as sd 0, not as a math domain error
    cov2 = np.diag([1e-6, 1e-6, -1e-30])
    s3 = unc.draw_samples(3, 1, {"mu_c": 1.0, "delta_mu": 1.0}, DEFAULT, covariance=cov2)
    assert s3.sd == {"mu_c": pytest.approx(1e-3), "delta_mu": pytest.approx(1e-3)}


@pytest.mark.parametrize("n", [0, -3, 2.5, True, False])
def test_sample_count_must_be_a_whole_number_of_at_least_one(n):
    """0, negative, fractional or boolean counts are usage errors."""
    with pytest.raises(UsageError) as e:
        unc.draw_samples(n, 1, {"mu_c": 0.01}, DEFAULT)
    assert str(e.value) == f"the number of samples must be a whole number >= 1, got {n!r}"


def test_one_sample_is_enough():
    """n = 1 is a valid Monte Carlo (the boundary of n >= 1)."""
    s = unc.draw_samples(1, 1, {"mu_c": 0.0}, DEFAULT)
    assert s.n == 1 and s.values["mu_c"].tolist() == [DEFAULT.mu_c]


@pytest.mark.parametrize("sd, message", [
    ({"k2": 1.0}, "cannot vary 'k2': choose from mu_c, delta_mu, omega_s"),
    ({"mu_c": -1e-3}, "spread of mu_c must be finite and >= 0, got -0.001"),
    ({"omega_s": math.inf}, "spread of omega_s must be finite and >= 0, got inf"),
    ({"omega_s": math.nan}, "spread of omega_s must be finite and >= 0, got nan"),
])
def test_bad_standard_deviations_are_refused(sd, message):
    """A negative, infinite or unknown sd mapping never reaches the random draws."""
    with pytest.raises(UsageError) as e:
        unc.draw_samples(3, 1, sd, DEFAULT)
    assert str(e.value) == message


def test_draws_outside_the_physical_range_are_refused_with_their_count():
    """mu_c, delta_mu < 0 or omega_s <= 0 draws: the message counts them (same seed
    computed again by hand)."""
    z = np.random.default_rng(5).standard_normal((50, 3))
    for j, name in enumerate(FIT):
        sd = 3 * getattr(DEFAULT, name)
        k = int(np.sum(getattr(DEFAULT, name) + sd * z[:, j] < 0))
        assert 0 < k < 50
        with pytest.raises(UsageError) as e:
            unc.draw_samples(50, 5, {name: sd}, DEFAULT)
        assert str(e.value) == (f"spread too large: {k} of 50 draws of {name} are outside "
                                "its physical range (mu_c, delta_mu >= 0, omega_s > 0)")


def test_zero_friction_parameters_are_inside_the_physical_range():
    """mu_c = 0 and delta_mu = 0 are allowed (>= 0), only omega_s must be > 0."""
    base = DEFAULT.with_values(mu_c=0.0, delta_mu=0.0)
    s = unc.draw_samples(4, 1, {"mu_c": 0.0, "delta_mu": 0.0}, base)
    assert s.values["mu_c"].tolist() == [0.0] * 4 and s.values["delta_mu"].tolist() == [0.0] * 4
    with pytest.raises(UsageError, match="4 of 4 draws of omega_s"):
        unc.draw_samples(4, 1, {"omega_s": 0.0}, DEFAULT.with_values(omega_s=0.0))


# --------------------------------------------------------------------------- the y-block

def test_y_block_is_the_jacobian_y_rows_linear_in_the_negative_damping():
    """A0 + n D equals physics.jacobian's y-block at any force (n = F n1); the x-block is
    stable and its growth rate is the largest real part of its eigenvalues."""
    b = unc.y_block(DEFAULT)
    y, x = np.array(unc.Y_INDEX), np.array(unc.X_INDEX)
    assert unc.Y_INDEX == (0, 1, 2, 7, 8, 9) and unc.X_INDEX == (3, 4, 5, 6, 10, 11, 12, 13)
    for F, rpm in ((700.0, 25.0), (1500.0, 150.0)):
        J = np.array(physics.jacobian(F, rpm * RPM, DEFAULT))
        n = F * _n1_by_hand(rpm, DEFAULT)
        np.testing.assert_allclose(b.A0 + n * b.D, J[np.ix_(y, y)], rtol=1e-12, atol=1e-9)
    # D only carries the friction slope on the two linings' velocity rows
    J0 = np.array(physics.jacobian(0.0, 1.0, DEFAULT))
    np.testing.assert_array_equal(b.A0, J0[np.ix_(y, y)])
    lam = np.linalg.eigvals(J0[np.ix_(x, x)])
    assert b.x_growth == pytest.approx(lam.real.max(), rel=1e-12) and b.x_growth < 0
    assert b.x_unstable == 0 and isinstance(b.x_unstable, int)
    assert np.count_nonzero(b.D) == 2


@pytest.mark.parametrize("where, in_J0", [((0, 3), True), ((3, 0), True), ((4, 4), False)])
def test_y_block_refuses_a_jacobian_that_couples_x_and_y(monkeypatch, where, in_J0):
    """If the x-motion reached y (or y the x-motion), or the force reached the x-block,
    the 6x6 shortcut would be wrong: it must refuse."""
    real = physics.jacobian

    def jac(F, Omega, p):
        # in_J0: the coupling is there at F = 0; else it appears only with F (J1 != J0)
        return _with(real(F, Omega, p), where, 1.0 if in_J0 else F)

    monkeypatch.setattr(unc.physics, "jacobian", jac)
    with pytest.raises(UsageError) as e:
        unc.y_block(DEFAULT)
    assert str(e.value) == "the Jacobian is not block diagonal in x and y: cannot use the y-block"


def _with(J, where, add):
    J = np.array(J)
    J[where] += add
    return J.tolist()


def test_unstable_x_block_is_counted(monkeypatch):
    """x_unstable counts x eigenvalues with real part above ZERO_TOL (a large positive
    entry on a position row, J[3, 3], gives one real eigenvalue near +1e6)."""
    real = physics.jacobian
    monkeypatch.setattr(unc.physics, "jacobian",
                        lambda F, Omega, p: _with(real(F, Omega, p), (3, 3), 1e6))
    b = unc.y_block(DEFAULT)
    assert b.x_unstable == 1 and b.x_growth > 0


def test_unit_negative_damping_is_the_stribeck_slope_per_newton():
    """n1 = Delta mu exp(-v/omega_s) / (omega_s R_E) for each sample and speed (delta = 1)."""
    s = unc.draw_samples(3, 4, {"delta_mu": 0.01, "omega_s": 2.0}, DEFAULT)
    speeds = [15.0, 83.0, 250.0]
    n1 = unc.unit_negative_damping(s, speeds)
    assert n1.shape == (3, 3)
    for i in range(3):
        for j, v in enumerate(speeds):
            assert n1[i, j] == pytest.approx(_n1_by_hand(v, s.parameters(i)), rel=1e-13)


def test_batched_growth_is_the_largest_real_part_and_the_unstable_count():
    """Against np.linalg.eigvals one matrix at a time, with the input's shape kept, and
    across the memory batches (batch size made small)."""
    b = unc.y_block(DEFAULT)
    n = np.array([[0.0, 10.0, 20.0], [30.0, 60.0, 200.0]])
    ref_g = np.empty(n.shape)
    ref_c = np.empty(n.shape, dtype=int)
    for idx in np.ndindex(n.shape):
        re_ = np.linalg.eigvals(b.A0 + n[idx] * b.D).real
        ref_g[idx], ref_c[idx] = re_.max(), np.sum(re_ > 1e-9)
    for batch in (150_000, 4, 1):
        unc_batch = unc._BATCH
        try:
            unc._BATCH = batch
            g, c = unc.batched_growth(b, n)
        finally:
            unc._BATCH = unc_batch
        assert g.shape == n.shape and c.shape == n.shape and c.dtype == np.int64
        np.testing.assert_allclose(g, ref_g, rtol=1e-12, atol=1e-12)
        np.testing.assert_array_equal(c, ref_c)
    assert ref_c[0, 0] == 0 and ref_c[1, 2] >= 2


def test_unstable_count_uses_the_zero_tolerance_band():
    """A real part of 5e-10 (inside ZERO_TOL = 1e-9) is not counted, 2e-9 is."""
    blk = unc.YBlock(A0=np.diag([5e-10, -1, -1, -1, -1, 2e-9]), D=np.zeros((6, 6)),
                     x_unstable=0, x_growth=-1.0)
    g, c = unc.batched_growth(blk, np.array([0.0]))
    assert g[0] == 2e-9 and c[0] == 1


def test_critical_negative_damping_gives_the_nominal_critical_force():
    """n* / n1(25 rpm) is the 488.46 N nominal boundary (MODEL_SPEC.md) and n* /
    n1(150 rpm) the full model's critical force; growth is 0 at n*, < 0 below, > 0 above."""
    b = unc.y_block(DEFAULT)
    n_star = unc.critical_negative_damping(b)
    assert n_star / _n1_by_hand(25.0, DEFAULT) == pytest.approx(488.46, abs=0.01)
    assert n_star / _n1_by_hand(150.0, DEFAULT) == pytest.approx(
        critical_force(150.0, 2, p=DEFAULT), rel=1e-9)
    g, _ = unc.batched_growth(b, np.array([n_star * (1 - 1e-6), n_star, n_star * (1 + 1e-6)]))
    assert g[0] < 0 < g[2] and abs(g[1]) < 1e-9


def test_critical_negative_damping_found_beyond_the_first_bracket():
    """A block that turns unstable only at n = 5.5 (hi doubled 1 -> 8) gives 5.5."""
    A0 = np.diag([-5.5, -1, -1, -1, -1, -1.0])
    D = np.zeros((6, 6))
    D[0, 0] = 1.0
    n_star = unc.critical_negative_damping(unc.YBlock(A0, D, 0, -1.0))
    assert n_star == pytest.approx(5.5, abs=1e-11)
    A0[0, 0] = -0.25   # inside the first bracket [0, 1]
    assert unc.critical_negative_damping(unc.YBlock(A0, D, 0, -1.0)) == pytest.approx(0.25, abs=1e-12)
    A0[0, 0] = -1.0    # exactly at hi = 1: growth 0 there is not yet unstable
    assert unc.critical_negative_damping(unc.YBlock(A0, D, 0, -1.0)) == pytest.approx(1.0, abs=1e-12)


def test_critical_negative_damping_refuses_blocks_without_one_first_crossing():
    """Unstable at n = 0 or never unstable: RuntimeError each with its reason; an onset
    far out (3e11, below the 1e12 search limit) is still found."""
    D = np.zeros((6, 6))
    D[0, 0] = 1.0
    with pytest.raises(RuntimeError, match="^the y-block is unstable without friction slope$"):
        unc.critical_negative_damping(unc.YBlock(np.diag([0.0, -1, -1, -1, -1, -1]), D, 0, -1.0))
    with pytest.raises(RuntimeError, match="^no instability found for any negative damping$"):
        unc.critical_negative_damping(unc.YBlock(-np.eye(6), np.zeros((6, 6)), 0, -1.0))
    # far beyond: turns unstable only at n = 3e11 (< 1e12 after doubling) is still found
    A0 = -np.eye(6)
    A0[0, 0] = -3e11
    assert unc.critical_negative_damping(unc.YBlock(A0, D, 0, -1.0)) == pytest.approx(3e11, rel=1e-9)


# --------------------------------------------------------------------------- chunk kernel

def test_chunk_kernel_counts_and_critical_forces_match_the_full_model():
    """Per cell the unstable count equals harness.analysis.linear's verdict sample by
    sample; F_crit per sample is boundary.critical_force; the count histogram adds up."""
    s = unc.draw_samples(5, 8, {"delta_mu": 3 * SE["delta_mu"], "omega_s": 3 * SE["omega_s"]},
                         DEFAULT)
    speeds, forces = (25.0, 150.0), (450.0, 500.0, 800.0)
    task = unc.ChunkTask(values=s.values, base=DEFAULT, forces=forces, speeds=speeds)
    (r,) = unc.chunk_kernels([task])
    assert r["n"] == 5
    g_ref = np.empty((5, 2, 3))
    c_ref = np.empty((5, 2, 3), dtype=int)
    for i in range(5):
        p = s.parameters(i)
        for j, v in enumerate(speeds):
            assert r["f_crit"][i, j] == pytest.approx(critical_force(v, 2, p=p), rel=1e-8)
            for k, F in enumerate(forces):
                sp = linear.spectrum(F, v, p)
                g_ref[i, j, k], c_ref[i, j, k] = sp.growth_rate, sp.n_unstable
    np.testing.assert_array_equal(r["k_unstable"], (g_ref > 1e-9).sum(axis=0))
    np.testing.assert_allclose(r["max_growth"], g_ref.max(axis=0), rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(r["min_growth"], g_ref.min(axis=0), rtol=1e-9, atol=1e-9)
    hist = np.stack([(c_ref == c).sum(axis=0) for c in range(7)])
    np.testing.assert_array_equal(r["count_hist"], hist)
    assert 0 < r["k_unstable"].sum() < 30     # the cells straddle the boundary


def test_chunk_kernel_sample_that_never_turns_unstable_has_infinite_critical_force():
    """delta_mu = 0 (no friction slope): F_crit = inf and no cell is unstable."""
    values = {"mu_c": np.array([0.27]), "delta_mu": np.array([0.0]),
              "omega_s": np.array([DEFAULT.omega_s])}
    (r,) = unc.chunk_kernels([unc.ChunkTask(values, DEFAULT, (1500.0,), (15.0,))])
    assert r["f_crit"].tolist() == [[math.inf]]
    assert r["k_unstable"].tolist() == [[0]] and r["count_hist"][0].tolist() == [[1]]


def test_chunk_kernel_adds_the_unstable_x_eigenvalues_to_the_count(monkeypatch):
    """count_hist is by all unstable eigenvalues: an unstable x-block shifts it by one."""
    real = physics.jacobian
    monkeypatch.setattr(unc.physics, "jacobian",
                        lambda F, Omega, p: _with(real(F, Omega, p), (3, 3), 1e6))
    values = {n: np.array([getattr(DEFAULT, n)]) for n in FIT}
    (r,) = unc.chunk_kernels([unc.ChunkTask(values, DEFAULT, (300.0, 1500.0), (25.0,))])
    # 300 N at 25 rpm: the y-block is stable, so the one x eigenvalue is the whole count
    assert r["count_hist"][1, 0, 0] == 1 and r["count_hist"][0, 0, 0] == 0


def test_chunk_tasks_split_the_samples_in_order():
    """Chunks of chunk_size samples (last one shorter), copies, float grids."""
    s = unc.draw_samples(7, 2, {"mu_c": 0.01}, DEFAULT)
    tasks = unc._chunk_tasks(s, [400, 500], np.array([25, 150]), 3)
    assert [len(t.values["mu_c"]) for t in tasks] == [3, 3, 1]
    np.testing.assert_array_equal(np.concatenate([t.values["mu_c"] for t in tasks]),
                                  s.values["mu_c"])
    assert tasks[0].forces == (400.0, 500.0) and tasks[0].speeds == (25.0, 150.0)
    assert all(type(x) is float for x in tasks[0].forces + tasks[0].speeds)
    assert tasks[2].base is DEFAULT
    tasks[0].values["mu_c"][0] = -1.0
    assert s.values["mu_c"][0] != -1.0
    assert len(unc._chunk_tasks(s, [400], [25], 7)) == 1
    assert len(unc._chunk_tasks(s, [400], [25], 1)) == 7


# --------------------------------------------------------------------------- Wilson interval

def _wilson_by_hand(k, n, z):
    p = k / n
    c = (p + z * z / (2 * n)) / (1 + z * z / n)
    h = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return c - h, c + h


def test_wilson_interval_matches_the_textbook_formula():
    """3 of 10 at 95 % (z = 1.95996) and at 90 % (z = 1.64485); arrays element-wise."""
    lo, hi = unc.wilson_interval(3, 10)
    elo, ehi = _wilson_by_hand(3, 10, 1.959963984540054)
    assert lo == pytest.approx(elo, rel=1e-12) and hi == pytest.approx(ehi, rel=1e-12)
    assert lo == pytest.approx(0.10779, abs=1e-5) and hi == pytest.approx(0.60322, abs=1e-5)
    lo, hi = unc.wilson_interval(np.array([3, 7]), np.array([10, 20]), confidence=0.9)
    for i, (k, n) in enumerate(((3, 10), (7, 20))):
        elo, ehi = _wilson_by_hand(k, n, 1.6448536269514722)
        assert lo[i] == pytest.approx(elo, rel=1e-12) and hi[i] == pytest.approx(ehi, rel=1e-12)


def test_wilson_interval_ends_are_exact_at_zero_and_all():
    """k = 0 gives lower 0 exactly and k = n upper 1 exactly; the other end by formula."""
    z = 1.959963984540054
    lo, hi = unc.wilson_interval(np.array([0, 10]), 10)
    assert lo[0] == 0.0 and hi[1] == 1.0
    assert hi[0] == pytest.approx(z * z / (10 + z * z), rel=1e-12)
    assert lo[1] == pytest.approx(10 / (10 + z * z), rel=1e-12)
    # at n = 3 the formula leaves 5.6e-17 for k = 0: the end is set, not computed
    assert unc.wilson_interval(0, 3)[0] == 0.0
    lo, hi = unc.wilson_interval(1, 1)
    assert hi == 1.0 and lo == pytest.approx(1 / (1 + z * z), rel=1e-12)


@pytest.mark.parametrize("k, n", [(3, 2), (-1, 5), (0, 0), (np.array([1, 2]), np.array([3, 0.5]))])
def test_wilson_interval_refuses_impossible_counts(k, n):
    """k outside [0, n] or n < 1 is a usage error, not a nan interval."""
    with pytest.raises(UsageError, match=r"^wilson_interval needs 0 <= k <= n and n >= 1$"):
        unc.wilson_interval(k, n)


@pytest.mark.parametrize("confidence", [0.0, 1.0, -0.5, 1.5])
def test_wilson_interval_refuses_confidence_outside_zero_one(confidence):
    """Confidence 0 or 1 (infinite or empty interval) is refused."""
    with pytest.raises(UsageError) as e:
        unc.wilson_interval(1, 2, confidence)
    assert str(e.value) == f"confidence must be between 0 and 1, got {confidence!r}"


# --------------------------------------------------------------------------- sensitivities

def test_sensitivities_follow_the_closed_form_of_the_critical_force():
    """F_crit = c / delta_mu: the central difference with step h is -F x/(x^2 - h^2);
    mu_c has none; step and per-standard-error scale by rel_step and the se."""
    speeds = (25.0, 150.0)
    sens = unc.sensitivities(speeds, DEFAULT, names=("delta_mu", "mu_c"), rel_step=0.5)
    assert [s.name for s in sens] == ["delta_mu", "mu_c"]
    dm = sens[0]
    x, h = DEFAULT.delta_mu, 0.5 * SE["delta_mu"]
    assert dm.step == h
    fc = np.array([critical_force(v, 2, p=DEFAULT) for v in speeds])
    assert fc[0] == pytest.approx(488.46, abs=0.01)
    np.testing.assert_allclose(dm.derivative, -fc * x / (x * x - h * h), rtol=1e-7)
    np.testing.assert_allclose(dm.per_standard_error, dm.derivative * SE["delta_mu"], rtol=1e-15)
    assert sens[1].step == 0.5 * SE["mu_c"]
    np.testing.assert_array_equal(sens[1].derivative, [0.0, 0.0])
    # the default names are the fit's three, in order, with the default step of 1 se
    assert [(s.name, s.step) for s in unc.sensitivities([25.0], DEFAULT)] == [
        (n, SE[n]) for n in FIT]


def test_sensitivity_of_omega_s_uses_the_level_two_critical_force():
    """F_crit = C omega_s exp(v/omega_s) (n1 is proportional to exp(-v/w)/w, n* fixed):
    the derivative is the central difference of that closed form, not a one-sided one."""
    w, h = DEFAULT.omega_s, SE["omega_s"]
    (s,) = unc.sensitivities([83.0], DEFAULT, names=("omega_s",))
    v = 83.0 * RPM
    fc = critical_force(83.0, 2, p=DEFAULT)
    C = fc / (w * math.exp(v / w))
    expected = C * ((w + h) * math.exp(v / (w + h)) - (w - h) * math.exp(v / (w - h))) / (2 * h)
    assert s.derivative[0] == pytest.approx(expected, rel=1e-6)
    assert s.per_standard_error[0] == pytest.approx(expected * h, rel=1e-6)


def test_sensitivity_where_the_critical_force_is_infinite_is_nan():
    """At 4000 rpm no force up to F_MAX destabilizes: derivative nan, not 0 or inf."""
    (s,) = unc.sensitivities([25.0, 4000.0], DEFAULT, names=("delta_mu",))
    assert math.isfinite(s.derivative[0]) and math.isnan(s.derivative[1])


# --------------------------------------------------------------------------- Monte Carlo

def test_monte_carlo_cells_agree_with_the_full_model_sample_by_sample():
    """k_unstable per cell = number of samples whose full 14x14 growth rate is > 0;
    probability k/n; Wilson bounds; nominal count and boundary from the base."""
    res = _mc(n=10, seed=3, spread="3")
    assert res.probability.shape == (2, 3) and res.k_unstable.dtype == np.int64
    k = np.zeros((2, 3), dtype=int)
    for i in range(10):
        p = res.samples.parameters(i)
        for a, v in enumerate(res.speeds):
            for b, F in enumerate(res.forces):
                k[a, b] += linear.spectrum(F, v, p).growth_rate > 1e-9
    np.testing.assert_array_equal(res.k_unstable, k)
    np.testing.assert_array_equal(res.probability, k / 10)
    lo, hi = unc.wilson_interval(k, 10)
    np.testing.assert_array_equal(res.lower, lo)
    np.testing.assert_array_equal(res.upper, hi)
    np.testing.assert_array_equal(res.count_hist.sum(axis=0), np.full((2, 3), 10))
    np.testing.assert_array_equal(res.deterministic,
                                  [critical_force(v, 2, p=DEFAULT) for v in (25.0, 150.0)])
    np.testing.assert_array_equal(res.nominal_count,
                                  [[linear.spectrum(F, v, DEFAULT).n_unstable
                                    for F in (400.0, 500.0, 800.0)] for v in (25.0, 150.0)])
    # nominal F_crit 488 N (25 rpm) and 793 N (150 rpm); 800 N at 25 rpm is past the
    # second pair's onset (Table 3: 4 unstable)
    assert res.nominal_count.tolist() == [[0, 2, 4], [0, 0, 2]]
    assert res.f_crit.shape == (10, 2) and res.confidence == 0.95
    assert res.forces.tolist() == [400.0, 500.0, 800.0] and res.speeds.tolist() == [25.0, 150.0]
    assert res.confirmation == []


def test_monte_carlo_numbers_do_not_depend_on_the_chunking():
    """Chunks of 1, 4 or all samples give identical counts and critical forces; the
    seed reaches the draws."""
    a = _mc(n=9, seed=4, chunk_size=1)
    b = _mc(n=9, seed=4, chunk_size=4)
    c = _mc(n=9, seed=4)
    for r in (b, c):
        np.testing.assert_array_equal(a.f_crit, r.f_crit)
        np.testing.assert_array_equal(a.count_hist, r.count_hist)
        np.testing.assert_array_equal(a.k_unstable, r.k_unstable)
    ref = unc.draw_samples(9, 4, unc.parse_spread(None), DEFAULT)
    for n in FIT:
        np.testing.assert_array_equal(a.samples.values[n], ref.values[n])
    assert a.samples.seed == 4


def test_monte_carlo_spread_mapping_fills_missing_names_with_one_se():
    """A name -> sd mapping is used as given; varied names it lacks get 1 se."""
    res = _mc(n=3, spread={"omega_s": 2.0}, vary=("delta_mu", "omega_s"))
    assert res.samples.sd == {"omega_s": 2.0, "delta_mu": SE["delta_mu"]}
    np.testing.assert_array_equal(res.samples.values["mu_c"], np.full(3, DEFAULT.mu_c))
    res = _mc(n=3, spread="2", vary=("mu_c",))
    assert res.samples.sd == {"mu_c": pytest.approx(2 * SE["mu_c"])}


def test_monte_carlo_uses_the_covariance_and_the_confidence_given():
    """covariance replaces the spread; confidence reaches the Wilson interval."""
    cov = np.diag([0.0, SE["delta_mu"] ** 2, 0.0])
    res = _mc(n=6, seed=2, covariance=cov, confidence=0.8, spread="5", vary=("delta_mu",))
    z = np.random.default_rng(2).standard_normal((6, 3))
    np.testing.assert_allclose(res.samples.values["delta_mu"],
                               DEFAULT.delta_mu + SE["delta_mu"] * z[:, 1], rtol=1e-12)
    np.testing.assert_array_equal(res.samples.values["omega_s"], np.full(6, DEFAULT.omega_s))
    lo, hi = unc.wilson_interval(res.k_unstable, 6, 0.8)
    np.testing.assert_array_equal(res.lower, lo)
    np.testing.assert_array_equal(res.upper, hi)
    assert res.confidence == 0.8


def test_monte_carlo_default_grids_are_the_paper_s_table():
    """Without forces/speeds the map is the paper's Table 3 grid."""
    res = unc.monte_carlo(2, 1, base=DEFAULT, scheduler="serial", spread="0")
    assert res.forces.tolist() == [300.0, 400.0, 500.0, 600.0, 700.0, 800.0, 1000.0, 1200.0,
                                   1500.0]
    assert res.speeds.tolist() == [15.0, 25.0, 42.0, 83.0, 100.0, 150.0, 200.0, 250.0]
    assert res.k_unstable.shape == (8, 9)
    np.testing.assert_array_equal(res.probability, (res.nominal_count > 0).astype(float))


@pytest.mark.parametrize("kw, message", [
    (dict(confidence=1.0), "confidence must be between 0 and 1, got 1.0"),
    (dict(confidence=0.0), "confidence must be between 0 and 1, got 0.0"),
    (dict(chunk_size=0), "chunk_size must be >= 1, got 0"),
    (dict(forces=[]), "the force grid is empty"),
    (dict(speeds=[0.0]), "the speed grid must hold finite values > 0, got [0.0]"),
])
def test_monte_carlo_refuses_bad_options(kw, message):
    """Bad confidence, chunk size or grids fail before any sampling."""
    with pytest.raises(UsageError) as e:
        _mc(n=2, **kw)
    assert str(e.value) == message


def test_monte_carlo_with_one_chunk_size_one_sample():
    """chunk_size = 1 and n = 1 are valid: std of one sample is reported as 0."""
    res = _mc(n=1, chunk_size=1)
    st = res.f_crit_stats()
    np.testing.assert_array_equal(st["std"], [0.0, 0.0])
    np.testing.assert_array_equal(st["mean"], res.f_crit[0])


def test_f_crit_stats_are_mean_sample_std_and_quantiles():
    """mean, ddof = 1 std and 5/50/95 % quantiles of each speed's critical forces,
    computed by hand on a synthetic set (no Monte Carlo needed)."""
    res = _mc(n=2)
    res.f_crit = np.array([[1.0, 10.0], [2.0, 10.0], [3.0, 40.0], [4.0, 20.0], [5.0, 10.0]])
    st = res.f_crit_stats()
    np.testing.assert_allclose(st["mean"], [3.0, 18.0])
    np.testing.assert_allclose(st["std"], [math.sqrt(2.5), math.sqrt(170.0)], rtol=1e-14)
    # linear interpolation between order statistics: q at (n - 1) q = 4 q
    np.testing.assert_allclose(st["q05"], [1.2, 10.0])
    np.testing.assert_allclose(st["q50"], [3.0, 10.0])
    np.testing.assert_allclose(st["q95"], [4.8, 36.0])


def test_p_matches_paper_is_the_share_with_the_table_3_count():
    """Share of samples whose eigenvalue count is Table 3's; None off the table."""
    res = _mc(n=4, forces=[500.0, 555.0], speeds=[15.0, 25.0])
    res.count_hist = np.zeros((7, 2, 2), dtype=np.int64)
    res.count_hist[2, 0, 0] = 3      # Table 3 at 15 rpm, 500 N: 2 unstable
    res.count_hist[0, 0, 0] = 1
    res.count_hist[2, 1, 0] = 1      # Table 3 at 25 rpm, 500 N: 2 unstable
    res.count_hist[4, 1, 0] = 3
    assert res.p_matches_paper(0, 0) == 0.75
    assert res.p_matches_paper(1, 0) == 0.25
    assert res.p_matches_paper(0, 1) is None


def test_linearized_sd_is_the_root_sum_of_squares():
    """sqrt(sum (dF/dp sd_p)^2) per speed; a parameter without an sd adds nothing."""
    res = _mc(n=2, spread={"delta_mu": 0.002, "omega_s": 3.0}, vary=("delta_mu", "omega_s"))
    sens = [unc.Sensitivity("delta_mu", 1.0, np.array([1000.0, -2000.0]), np.zeros(2)),
            unc.Sensitivity("omega_s", 1.0, np.array([4.0, 0.5]), np.zeros(2)),
            unc.Sensitivity("mu_c", 1.0, np.array([100.0, 100.0]), np.zeros(2))]
    np.testing.assert_allclose(unc.linearized_sd(res, sens),
                               [math.sqrt(4 + 144), math.sqrt(16 + 2.25)], rtol=1e-15)


# --------------------------------------------------------------------------- confirmation

@pytest.fixture(scope="module")
def straddling():
    """A small Monte Carlo whose 500 N cells are between 0 and 1 and 300/1500 N are not."""
    res = unc.monte_carlo(30, 5, spread="3", base=DEFAULT.with_values(A_piston=5e-4),
                          scheduler="serial", speeds=[25.0, 150.0],
                          forces=[300.0, 500.0, 800.0, 1500.0])
    return res


def test_confirmation_items_prefer_uncertain_cells_and_are_reproducible(straddling):
    """Items come from cells with 0 < P < 1, distinct (sample, cell) pairs drawn with
    SeedSequence([seed, 1]) (reproducible, another seed another draw); each carries the
    sample's parameters and its full-model linearization; the base's extra change
    (A_piston) is shown."""
    res = straddling
    P = res.probability
    cells = {(res.speeds[iv], res.forces[iF]) for iv, iF in np.argwhere((P > 0) & (P < 1))}
    assert 0 < len(cells) < P.size
    items = unc.confirmation_items(res, 5)
    assert len({(it.rpm, it.F, it.sample) for it in items}) == 5
    for it in items:
        assert (it.rpm, it.F) in cells and 0 <= it.sample < 30
        p = res.samples.parameters(it.sample)
        assert it.p == p
        assert it.params == (("mu_c", p.mu_c), ("delta_mu", p.delta_mu),
                             ("omega_s", p.omega_s), ("A_piston", 5e-4))
        s = linear.spectrum(it.F, it.rpm, p)
        assert it.linear_growth == s.growth_rate and it.linear_unstable is (s.n_unstable > 0)
    # an explicit seed is another stream; the same seed gives the same items
    assert unc.confirmation_items(res, 5, seed=5) == items
    assert unc.confirmation_items(res, 5, seed=6) != items


def test_confirmation_items_fall_back_to_all_cells_when_every_cell_is_decided():
    """With P only 0 or 1 every cell is a candidate (not an empty list or an error): 6 runs
    of 3 samples x 2 cells are each pair exactly once."""
    res = _mc(n=3, spread="0", forces=[300.0, 1500.0], speeds=[25.0])
    assert set(res.probability.ravel().tolist()) == {0.0, 1.0}
    items = unc.confirmation_items(res, 6, seed=0)
    assert sorted((it.F, it.sample) for it in items) == [(F, i) for F in (300.0, 1500.0)
                                                         for i in range(3)]
    for it in items:
        assert it.linear_unstable is (it.F == 1500.0)
        assert it.params == (("mu_c", DEFAULT.mu_c), ("delta_mu", DEFAULT.delta_mu),
                             ("omega_s", DEFAULT.omega_s))


@pytest.mark.parametrize("n", [-1, 1.5, True])
def test_confirmation_count_must_be_a_whole_number(n):
    """A negative, fractional or boolean count is a usage error."""
    res = _mc(n=2)
    with pytest.raises(UsageError) as e:
        unc.confirmation_items(res, n)
    assert str(e.value) == f"the confirmation count must be a whole number >= 0, got {n!r}"


def test_zero_confirmations_give_no_items():
    """n = 0 returns an empty list without drawing."""
    assert unc.confirmation_items(_mc(n=2), 0) == []
    assert len(unc.confirmation_items(_mc(n=2), 1)) == 1


class _StubRunner:
    """Stands in for FMURunner: records what it is opened with and closed."""

    opened = []

    def __init__(self, path):
        self.path = path

    def __enter__(self):
        _StubRunner.opened.append(self.path)
        return self

    def __exit__(self, *exc):
        _StubRunner.opened.append("closed")
        return False


def _stub_run_verdict(calls):
    from harness.analysis import verdict as V

    def run_verdict(runner, F, rpm, p, stop_time, output_interval, fit_start, rate_threshold):
        calls.append((runner.path, F, rpm, p, stop_time, output_interval, fit_start,
                      rate_threshold))
        # a synthetic run: grows at 1 1/s above 600 N, decays at -1 1/s below
        if F > 600:
            return V.Verdict("growing", 1.0, 1.0, 0.0), None
        return V.Verdict("limit cycle" if rpm < 20 else "decaying", -1.0, -1.0,
                         0.3 if rpm < 20 else 0.0), None
    return run_verdict


def test_confirm_chunk_judges_each_run_beside_the_linearization(monkeypatch):
    """One runner per chunk, settings passed through, rate threshold 0; 'agree' when the
    time-domain verdict and the eigenvalue verdict (marginal band ZERO_TOL) match."""
    import harness.analysis.time_domain as td
    import harness.simulation.fmu as fmu

    calls = []
    _StubRunner.opened = []
    monkeypatch.setattr(fmu, "FMURunner", _StubRunner)
    monkeypatch.setattr(td, "run_verdict", _stub_run_verdict(calls))
    p = DEFAULT
    items = [unc.ConfirmItem(0, 700.0, 25.0, (("mu_c", 0.27),), 0.5, True, p=p),
             unc.ConfirmItem(1, 500.0, 25.0, (("mu_c", 0.28),), 0.5, True, p=p),
             unc.ConfirmItem(2, 500.0, 15.0, (("k2", 1.0),), -0.2, False, p=p),
             unc.ConfirmItem(3, 500.0, 25.0, (), 5e-10, True, p=p)]
    settings = unc.ConfirmSettings("x.fmu", stop_time=1.5, output_interval=2e-3, fit_start=0.4)
    rows = unc.confirm_chunk(items, settings)
    assert _StubRunner.opened == ["x.fmu", "closed"]
    assert calls[0] == ("x.fmu", 700.0, 25.0, p, 1.5, 2e-3, 0.4, 0.0)
    assert rows[0] == {"sample": 0, "F": 700.0, "rpm": 25.0, "mu_c": 0.27, "linear_growth": 0.5,
                       "linear_unstable": True, "td_verdict": "growing", "td_growth": 1.0,
                       "td_sticks_late": False, "td_unstable": True, "agree": True}
    assert rows[1]["td_verdict"] == "decaying" and rows[1]["agree"] is False
    assert rows[2]["k2"] == 1.0 and rows[2]["td_verdict"] == "limit cycle"
    assert rows[2]["td_sticks_late"] is True and rows[2]["td_unstable"] is True
    assert rows[2]["agree"] is False        # stable linearization, limit cycle in time
    assert rows[3]["agree"] is False        # growth inside ZERO_TOL: marginal, not agree
    d = unc.ConfirmSettings("f")
    assert (d.stop_time, d.output_interval, d.fit_start) == (2.0, 1e-3, 0.5)


def test_confirm_maps_the_chunks_in_order_through_the_engine(monkeypatch):
    """confirm runs every item (serial engine, chunks of 2) and keeps the item order."""
    import harness.analysis.time_domain as td
    import harness.simulation.fmu as fmu

    calls = []
    _StubRunner.opened = []
    monkeypatch.setattr(fmu, "FMURunner", _StubRunner)
    monkeypatch.setattr(td, "run_verdict", _stub_run_verdict(calls))
    items = [unc.ConfirmItem(i, F, 25.0, (), g, g > 0, p=DEFAULT)
             for i, (F, g) in enumerate(((700.0, 1.0), (500.0, -1.0), (800.0, 2.0)))]
    rows = unc.confirm(items, unc.ConfirmSettings("y.fmu"), scheduler="serial", chunk_size=2)
    assert [r["sample"] for r in rows] == [0, 1, 2]
    assert [r["agree"] for r in rows] == [True, True, True]
    assert _StubRunner.opened == ["y.fmu", "closed", "y.fmu", "closed"]
    assert calls[0][4:] == (2.0, 1e-3, 0.5, 0.0)


def test_a_brake_without_a_stribeck_drop_is_stable_with_infinite_critical_force():
    """delta_mu = 0 (constant friction, no negative damping) is a valid brake: every cell
    stable, F_crit = inf, not a LinAlgError from a 0/0 friction direction D."""
    base = DEFAULT.with_values(delta_mu=0.0)
    np.testing.assert_allclose(unc.y_block(base).D, unc.y_block(DEFAULT).D, rtol=1e-9, atol=1e-9)
    res = _mc(n=4, base=base, vary=("mu_c",), forces=[400.0, 1500.0])
    np.testing.assert_array_equal(res.probability, np.zeros((2, 2)))
    assert np.all(np.isinf(res.f_crit)) and np.all(np.isinf(res.deterministic))
    assert res.nominal_count.tolist() == [[0, 0], [0, 0]]
    assert res.count_hist[0].tolist() == [[4, 4], [4, 4]]


def test_varied_parameter_with_zero_covariance_stays_at_its_value():
    """A fit without mu_c has a zero mu_c row; varying mu_c alone must leave it at the
    base value (no spread), not fail to factorize a zero matrix (LinAlgError)."""
    cov = np.zeros((3, 3))
    cov[1:, 1:] = [[1e-6, 0.0], [0.0, 1.0]]
    s = unc.draw_samples(3, 1, {"mu_c": 1.0}, DEFAULT, covariance=cov)
    np.testing.assert_array_equal(s.values["mu_c"], np.full(3, DEFAULT.mu_c))
    np.testing.assert_array_equal(s.values["omega_s"], np.full(3, DEFAULT.omega_s))
    assert s.sd == {"mu_c": 0.0}


# --------------------------------------------------------------------------- second batch: survivors

def _bump_block(k, a, onset=None):
    """y-block [[-a, n], [k - n, -a]] (+ optionally a mode -onset + n): real part of the
    pair -a + sqrt(n (k - n)) where n (k - n) > 0, else -a; the other modes at -1."""
    A0 = np.diag([-a, -a, -1.0, -1.0, -1.0, -1.0])
    A0[1, 0] = k
    D = np.zeros((6, 6))
    D[0, 1], D[1, 0] = 1.0, -1.0
    if onset is not None:
        A0[2, 2], D[2, 2] = -onset, 1.0
    return unc.YBlock(A0, D, 0, -1.0)


def test_critical_negative_damping_of_a_bump_is_its_first_crossing():
    """Growth -0.5 + sqrt(n (2 - n)) is > 0 only on (0.134, 1.866) and never again: the
    first bracket [0, 1] holds the onset 1 - sqrt(0.75); widening the bracket first (or
    asking for growth > 1) would miss the bump and report no instability."""
    n_star = unc.critical_negative_damping(_bump_block(2.0, 0.5))
    assert n_star == pytest.approx(1 - math.sqrt(0.75), abs=1e-10)


def test_critical_negative_damping_refuses_a_narrow_bump_below_the_root():
    """A bump positive only on (0.0035, 0.0055) and a mode turning unstable at 0.9: brentq
    finds 0.9, and the 400-point check below it must see the bump at n = 0.0045."""
    blk = _bump_block(0.009, math.sqrt(0.009 ** 2 / 4 - 1e-6), onset=0.9)
    g, _ = unc.batched_growth(blk, np.array([0.0045, 0.0184, 0.5, 0.95]))
    assert g[0] > 0 > g[1] and g[2] < 0 < g[3]
    with pytest.raises(RuntimeError) as e:
        unc.critical_negative_damping(blk)
    assert str(e.value) == "the growth rate crosses zero more than once below n*"


def test_sample_without_friction_slope_raises_no_division_warning():
    """F_crit = n* / n1 at n1 = 0 is inf without a RuntimeWarning printed to the user."""
    import warnings

    values = {"mu_c": np.array([0.27, 0.27]), "delta_mu": np.array([0.0, DEFAULT.delta_mu]),
              "omega_s": np.array([DEFAULT.omega_s] * 2)}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        (r,) = unc.chunk_kernels([unc.ChunkTask(values, DEFAULT, (400.0,), (25.0,))])
    assert r["f_crit"][0, 0] == math.inf
    assert r["f_crit"][1, 0] == pytest.approx(488.46, abs=0.01)


def test_integer_covariance_is_not_truncated():
    """An integer covariance (variance 2 of omega_s) gives sd sqrt(2), not a Cholesky
    factor truncated to the integer 1."""
    cov = np.array([[0, 0, 0], [0, 0, 0], [0, 0, 2]])
    s = unc.draw_samples(4, 3, {"omega_s": 1.0}, DEFAULT.with_values(omega_s=30.0), covariance=cov)
    z = np.random.default_rng(3).standard_normal((4, 3))
    np.testing.assert_allclose(s.values["omega_s"], 30.0 + math.sqrt(2) * z[:, 2], rtol=1e-12)
    assert s.sd == {"omega_s": pytest.approx(math.sqrt(2))}


def test_covariance_with_nothing_varied_keeps_the_base():
    """sd = {} with a covariance: no parameter moves (an empty block, not a crash)."""
    s = unc.draw_samples(3, 1, {}, DEFAULT, covariance=np.eye(3) * 1e-6)
    for n in FIT:
        np.testing.assert_array_equal(s.values[n], np.full(3, getattr(DEFAULT, n)))
    assert s.sd == {}


def test_slow_stribeck_velocity_below_one_rad_per_s_is_valid():
    """omega_s = 0.5 rad/s is physical (> 0): its draws are kept, not refused."""
    s = unc.draw_samples(3, 1, {"omega_s": 0.0}, DEFAULT.with_values(omega_s=0.5))
    assert s.values["omega_s"].tolist() == [0.5] * 3


def test_integer_grids_come_back_as_floats():
    """[400, 500] (ints) is returned as a float array, like the default grid."""
    g = unc.grid_values([400, 500], (300.0,), "force")
    assert g.dtype == np.float64 and g.tolist() == [400.0, 500.0]


def test_spread_value_with_a_capital_exponent():
    """1E-3 is a number: 'mu_c=1E-3abs' is 0.001, not a parse error."""
    assert unc.parse_spread("mu_c=1E-3abs")["mu_c"] == 0.001


def test_covariance_with_a_null_entry_is_a_usage_error(tmp_path):
    """A null in the matrix is refused as not finite (a UsageError, not a TypeError)."""
    path = _write_fit(tmp_path, ["mu_c"], [[None]], {})
    with pytest.raises(UsageError, match="the covariance must be a finite 1x1 matrix"):
        unc.read_covariance(path)


def test_negative_eigenvalue_floor_is_one_e_minus_twelve_for_small_matrices():
    """For a matrix of scale < 1 the floor is -1e-12 absolute: -1.5e-12 is refused."""
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as d:
        path = _write_fit(Path(d), ["mu_c", "delta_mu"], [[1e-6, 0.0], [0.0, -1.5e-12]], {})
        with pytest.raises(UsageError, match="not positive semi-definite"):
            unc.read_covariance(path)


def test_sample_std_of_two_samples_is_the_ddof_one_formula():
    """Two samples: std = |a - b| / sqrt(2) (ddof = 1), not 0."""
    res = _mc(n=2)
    res.f_crit = np.array([[1.0, 5.0], [3.0, 5.0]])
    np.testing.assert_allclose(res.f_crit_stats()["std"], [math.sqrt(2), 0.0], rtol=1e-15)


def test_monte_carlo_defaults_are_2000_samples_seed_0_and_the_paper_grid():
    """Without n_samples/seed: 2000 draws of seed 0; forces/speeds None: Table 3's grid."""
    res = unc.monte_carlo(base=DEFAULT, scheduler="serial", forces=[500.0], speeds=[25.0])
    assert res.samples.n == 2000 and res.samples.seed == 0
    z = np.random.default_rng(0).standard_normal((2000, 3))
    np.testing.assert_array_equal(res.samples.values["delta_mu"],
                                  DEFAULT.delta_mu + SE["delta_mu"] * z[:, 1])
    res = unc.monte_carlo(2, 1, base=DEFAULT, scheduler="serial", forces=None, speeds=None)
    assert res.probability.shape == (8, 9)


@pytest.mark.parametrize("confidence", [0.0, 1.0, 1.5])
def test_monte_carlo_checks_the_confidence_before_sampling(confidence):
    """A bad confidence is reported first, before the sample count is even looked at."""
    with pytest.raises(UsageError) as e:
        _mc(n=0, confidence=confidence)
    assert str(e.value) == f"confidence must be between 0 and 1, got {confidence!r}"


def test_confirm_chunk_marginal_band_is_zero_tol_not_the_sweep_s(monkeypatch):
    """linear growth +0.1 1/s (inside the sweep's 0.277 marginal band, outside ZERO_TOL)
    with a growing run agrees: the check uses rate threshold 0 on both sides."""
    import harness.analysis.time_domain as td
    import harness.simulation.fmu as fmu

    monkeypatch.setattr(fmu, "FMURunner", _StubRunner)
    monkeypatch.setattr(td, "run_verdict", _stub_run_verdict([]))
    rows = unc.confirm_chunk([unc.ConfirmItem(0, 700.0, 25.0, (), 0.1, True, p=DEFAULT)],
                             unc.ConfirmSettings("z.fmu"))
    assert rows[0]["agree"] is True


def _recording_map_chunks(monkeypatch):
    """Wrap engine.map_chunks: record the options, run the chunks serially in process."""
    from harness.simulation import engine

    real = engine.map_chunks
    seen = []

    def fake(func, items, workers=None, chunk_size=None, progress=True, desc="cells",
             scheduler=None, **kw):
        seen.append(dict(workers=workers, progress=progress, desc=desc, scheduler=scheduler))
        return real(func, items, chunk_size=chunk_size, progress=False, scheduler="serial", **kw)

    monkeypatch.setattr(engine, "map_chunks", fake)
    return seen


def test_monte_carlo_passes_scheduler_workers_and_progress_to_the_engine(monkeypatch):
    """The user's scheduler, workers and progress choice reach the engine, with the bar
    labelled 'sample chunks'; by default no bar is shown."""
    seen = _recording_map_chunks(monkeypatch)
    _mc(n=2, scheduler="dask-local:3", workers=3, progress=True)
    _mc(n=2, scheduler=None)
    assert seen == [dict(workers=3, progress=True, desc="sample chunks", scheduler="dask-local:3"),
                    dict(workers=None, progress=False, desc="sample chunks", scheduler=None)]


def test_confirm_passes_scheduler_workers_and_progress_to_the_engine(monkeypatch):
    """confirm hands its options to the engine, the bar labelled 'FMU runs'; no bar by
    default."""
    import harness.analysis.time_domain as td
    import harness.simulation.fmu as fmu

    monkeypatch.setattr(fmu, "FMURunner", _StubRunner)
    monkeypatch.setattr(td, "run_verdict", _stub_run_verdict([]))
    seen = _recording_map_chunks(monkeypatch)
    items = [unc.ConfirmItem(0, 700.0, 25.0, (), 1.0, True, p=DEFAULT)]
    unc.confirm(items, unc.ConfirmSettings("w.fmu"), scheduler="tcp://h:1", workers=4,
                progress=True)
    unc.confirm(items, unc.ConfirmSettings("w.fmu"))
    assert seen == [dict(workers=4, progress=True, desc="FMU runs", scheduler="tcp://h:1"),
                    dict(workers=None, progress=False, desc="FMU runs", scheduler=None)]


def test_covariance_accepted_as_rounding_is_also_sampled(tmp_path):
    """read_covariance accepts an eigenvalue down to -1e-12 as rounding; draw_samples must
    then sample it (the negative part as 0) instead of failing in the Cholesky factorization."""
    path = _write_fit(tmp_path, ["mu_c", "delta_mu"], [[1e-6, 0.0], [0.0, -1e-13]], {})
    _, cov, _ = unc.read_covariance(path)
    s = unc.draw_samples(5, 2, unc.parse_spread(None, vary=("mu_c", "delta_mu")), DEFAULT,
                         covariance=cov)
    z = np.random.default_rng(2).standard_normal((5, 3))
    np.testing.assert_array_equal(s.values["omega_s"], np.full(5, DEFAULT.omega_s))
    # mu_c: sd 1e-3 on its own normal column; delta_mu: no spread beyond the jitter's
    # sqrt(1e-15 * 1e-6) = 3e-11
    np.testing.assert_allclose(s.values["mu_c"] - DEFAULT.mu_c, 1e-3 * z[:, 0], rtol=1e-9)
    np.testing.assert_allclose(s.values["delta_mu"], DEFAULT.delta_mu, rtol=0, atol=1e-9)
    assert s.sd == {"mu_c": pytest.approx(1e-3), "delta_mu": 0.0}
    # perfectly correlated with a rounding-negative eigenvalue: the two move together
    m = 1e-6 * np.array([[1.0, 1.0], [1.0, 1.0 - 1e-7]])
    path = _write_fit(tmp_path, ["mu_c", "delta_mu"], m, {}, "b.json")
    _, cov, _ = unc.read_covariance(path)
    assert np.min(np.linalg.eigvalsh(m)) < -1e-15 * 1e-6
    s = unc.draw_samples(5, 2, unc.parse_spread(None), DEFAULT, covariance=cov)
    np.testing.assert_allclose(s.values["delta_mu"] - DEFAULT.delta_mu,
                               s.values["mu_c"] - DEFAULT.mu_c, rtol=0, atol=1e-9)
    assert np.all(np.abs(s.values["mu_c"] - DEFAULT.mu_c) > 1e-5)
