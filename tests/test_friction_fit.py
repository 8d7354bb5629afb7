"""fit-friction: the Stribeck law fitted to measured mu over speed (issue 12, part 1).

Synthetic data from known parameters are recovered within three standard errors, and the
standard errors are the real scatter of the estimates; the paper's Table 1 comes back from
its own curve (values exactly without noise; its standard errors with 1412 points uniform
over 0..400 rpm and sigma = 0.0077); the files keep the FMU's names and units; bad data
exit 2 with a message that says what is wrong.
"""
from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from discbrake7dof.physics import DEFAULT, FIT_STANDARD_ERROR, RPM

from harness.analysis import friction_fit as ff
from harness.cli import main
from harness.errors import UsageError
from harness.parameter_sets import read_ssv

TABLE1 = {"mu_c": DEFAULT.mu_c, "delta_mu": DEFAULT.delta_mu, "omega_s": DEFAULT.omega_s}
OTHER = DEFAULT.with_values(mu_c=0.30, delta_mu=0.10, omega_s=20.0, delta=1.6)


def _write(path, header, rows):
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)
    return path


def _csv_of(data, path, slip=False, R_E=DEFAULT.R_E):
    if slip:
        return _write(path, ["slip[m/s]", "mu"], [(repr(float(v * R_E)), repr(float(m))) for v, m in
                                                  zip(data.speed, data.mu)])
    return _write(path, ["rpm", "mu"], [(repr(float(v / RPM)), repr(float(m))) for v, m in
                                        zip(data.speed, data.mu)])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_known_parameters_come_back_within_three_standard_errors_delta_fixed(seed):
    fit = ff.fit_stribeck(ff.sample_paper_curve(n=300, noise=0.006, seed=seed, p=DEFAULT), {"delta": 1.0})
    assert fit.free == ["mu_c", "delta_mu", "omega_s"] and fit.parameters["delta"] == 1.0
    for name, truth in TABLE1.items():
        se = fit.std_errors[name]
        assert 0 < se < 0.1 * truth
        assert abs(fit.parameters[name] - truth) < 3 * se, name


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_known_parameters_come_back_within_three_standard_errors_delta_free(seed):
    fit = ff.fit_stribeck(ff.sample_paper_curve(n=400, noise=0.004, seed=seed, p=OTHER))
    assert fit.free == list(ff.NAMES)
    for name in ff.NAMES:
        truth, se = getattr(OTHER, name), fit.std_errors[name]
        assert 0 < se < 0.2 * truth
        assert abs(fit.parameters[name] - truth) < 3 * se, name


def test_standard_errors_are_the_scatter_of_the_estimates():
    """Over 30 noise realizations the estimates scatter as much as the standard errors say
    (a wrong covariance scale, e.g. s^2 left out or sqrt(w) applied twice, fails this)."""
    est, se = [], []
    for seed in range(30):
        fit = ff.fit_stribeck(ff.sample_paper_curve(n=200, noise=0.005, seed=100 + seed, p=DEFAULT),
                              {"delta": 1.0})
        est.append([fit.parameters[n] for n in TABLE1])
        se.append([fit.std_errors[n] for n in TABLE1])
    ratio = np.std(est, axis=0, ddof=1) / np.mean(se, axis=0)
    assert np.all((ratio > 0.7) & (ratio < 1.4)), ratio


def test_standard_errors_are_the_scatter_of_the_estimates_with_delta_free():
    est, se = [], []
    for seed in range(30):
        fit = ff.fit_stribeck(ff.sample_paper_curve(n=300, noise=0.004, seed=200 + seed, p=OTHER))
        est.append([fit.parameters[n] for n in ff.NAMES])
        se.append([fit.std_errors[n] for n in ff.NAMES])
    ratio = np.std(est, axis=0, ddof=1) / np.mean(se, axis=0)
    assert np.all((ratio > 0.7) & (ratio < 1.4)), ratio


def test_the_analytic_gradient_is_the_numerical_one():
    v = np.array([0.0, 3.0, 20.0, 45.0])
    params = {n: getattr(OTHER, n) for n in ff.NAMES}
    g = ff.gradient(v, params, ff.NAMES)
    for j, n in enumerate(ff.NAMES):
        h = 1e-6 * params[n]
        up, dn = dict(params), dict(params)
        up[n] += h
        dn[n] -= h
        assert g[:, j] == pytest.approx((ff.stribeck(v, up) - ff.stribeck(v, dn)) / (2 * h),
                                        rel=1e-6, abs=1e-10), n


def test_the_paper_s_table_1_comes_back_from_its_own_curve():
    exact = ff.fit_stribeck(ff.sample_paper_curve(n=1412, noise=0.0, p=DEFAULT), {"delta": 1.0})
    for name, truth in TABLE1.items():
        assert exact.parameters[name] == pytest.approx(truth, rel=1e-7)
    # 1412 points (the paper's count) uniform over its Figure 3 range 0..400 rpm with a
    # scatter of 0.0077 give Table 1's standard errors
    noisy = ff.fit_stribeck(ff.sample_paper_curve(n=1412, noise=0.0077, seed=7, p=DEFAULT), {"delta": 1.0})
    for name, truth in TABLE1.items():
        assert noisy.std_errors[name] == pytest.approx(FIT_STANDARD_ERROR[name], rel=0.15), name
        assert abs(noisy.parameters[name] - truth) < 3 * FIT_STANDARD_ERROR[name], name
    assert noisy.rmse == pytest.approx(0.0077, rel=0.05)


def test_confidence_band_is_the_delta_method_and_narrows_with_data():
    small = ff.fit_stribeck(ff.sample_paper_curve(n=60, noise=0.006, seed=3, p=DEFAULT), {"delta": 1.0})
    large = ff.fit_stribeck(ff.sample_paper_curve(n=1200, noise=0.006, seed=3, p=DEFAULT), {"delta": 1.0})
    v = np.array([0.0, 10.0, 30.0])
    lo, hi = small.band(v)
    g = ff.gradient(v, small.parameters, small.free)
    se = np.sqrt(np.diag(g @ small.covariance @ g.T))
    from scipy.stats import t
    assert np.allclose((hi - lo) / 2, t.ppf(0.975, small.dof) * se)
    assert np.all(lo < small.predict(v)) and np.all(small.predict(v) < hi)
    lo2, hi2 = large.band(v)
    assert np.all(hi2 - lo2 < 0.5 * (hi - lo))


def test_cli_files_keys_units_and_the_ssv_reads_back(tmp_path, capsys):
    data = _csv_of(ff.sample_paper_curve(n=400, noise=0.006, seed=5, p=DEFAULT), tmp_path / "mu.csv")
    out = tmp_path / "out"
    assert main(["fit-friction", str(data), "--fix", "delta=1", "--output-dir", str(out)]) == 0
    js = json.loads((out / "friction_fit.json").read_text())
    for key in ("parameters", "std_errors", "covariance", "n_points", "rmse", "r2"):
        assert key in js
    assert set(js["parameters"]) == set(ff.NAMES) == set(js["std_errors"])
    assert js["parameters"]["delta"] == 1.0 and js["std_errors"]["delta"] == 0.0
    assert js["covariance"]["names"] == ["mu_c", "delta_mu", "omega_s"]
    cov = np.array(js["covariance"]["matrix"])
    assert cov.shape == (3, 3) and np.allclose(cov, cov.T)
    assert math.sqrt(cov[2, 2]) == pytest.approx(js["std_errors"]["omega_s"])
    # omega_s in rad/s (the FMU's unit): Table 1's 257.76 rpm is 26.99 rad/s
    assert js["units"]["omega_s"] == "rad/s"
    assert js["parameters"]["omega_s"] == pytest.approx(DEFAULT.omega_s, rel=0.1)
    assert js["n_points"] == 400 and 0.8 < js["r2"] < 1 and js["rmse"] == pytest.approx(0.006, rel=0.15)
    back = read_ssv(out / "friction.ssv")
    assert back == pytest.approx(js["parameters"], rel=1e-15)
    assert (out / "friction_fit.png").stat().st_size > 10_000
    assert "omega_s" in capsys.readouterr().out


def test_slip_speed_in_m_per_s_uses_R_E(tmp_path):
    d = ff.sample_paper_curve(n=300, noise=0.006, seed=9, p=DEFAULT)
    a = ff.fit_stribeck(ff.read_friction_csv(_csv_of(d, tmp_path / "a.csv"), DEFAULT), {"delta": 1.0})
    p = DEFAULT.with_values(R_E=0.13)
    b = ff.fit_stribeck(ff.read_friction_csv(_csv_of(d, tmp_path / "b.csv", slip=True, R_E=0.13), p),
                        {"delta": 1.0})
    assert b.parameters == pytest.approx(a.parameters, rel=1e-8)
    out = tmp_path / "o"
    assert main(["fit-friction", str(tmp_path / "b.csv"), "--set", "R_E=0.13", "--fix", "delta=1",
                 "--output-dir", str(out)]) == 0
    js = json.loads((out / "friction_fit.json").read_text())
    assert js["parameters"]["omega_s"] == pytest.approx(a.parameters["omega_s"], rel=1e-8)
    assert js["display"]["v_s[m/s]"] == pytest.approx(a.parameters["omega_s"] * 0.13, rel=1e-8)


def test_a_weight_of_two_is_the_point_given_twice(tmp_path):
    d = ff.sample_paper_curve(n=60, noise=0.006, seed=4, p=DEFAULT)
    rows = [(repr(float(v / RPM)), repr(float(m))) for v, m in zip(d.speed, d.mu)]
    header = ["rpm", "mu", "weight"]
    weighted = ff.fit_stribeck(ff.read_friction_csv(_write(
        tmp_path / "w.csv", header, [r + ("2" if i in (5, 30) else "1",) for i, r in enumerate(rows)]), DEFAULT),
        {"delta": 1.0})
    twice = ff.fit_stribeck(ff.read_friction_csv(_write(
        tmp_path / "t.csv", ["rpm", "mu"], rows + [rows[5], rows[30]]), DEFAULT), {"delta": 1.0})
    plain = ff.fit_stribeck(ff.read_friction_csv(_write(tmp_path / "p.csv", ["rpm", "mu"], rows), DEFAULT),
                            {"delta": 1.0})
    assert weighted.parameters == pytest.approx(twice.parameters, rel=1e-7)
    assert weighted.parameters != pytest.approx(plain.parameters, rel=1e-6)


GOOD = [(str(10.0 * i), str(0.41 - 0.0004 * i)) for i in range(20)]


@pytest.mark.parametrize("header, rows, fix, message", [
    (["rpm", "friction"], GOOD, [], "missing column mu"),
    (["mu", "time"], [(m, v) for v, m in GOOD], [], "missing column rpm or slip"),
    (["rpm", "slip", "mu"], [(v, v, m) for v, m in GOOD], [], "not both"),
    (["rpm", "mu"], GOOD[:3] + [("40", "nan")], [], "not finite"),
    (["rpm", "mu"], GOOD[:5] + [("60", "0")], [], "must be > 0"),
    (["rpm", "mu"], GOOD[:5] + [("60", "x")], [], "not a number"),
    (["rpm", "mu"], GOOD[:3], [], "3 points for 4 free parameters"),
    (["rpm", "mu"], GOOD[:3], ["--fix", "delta=1"], "3 points for 3 free parameters"),
    (["rpm", "mu"], [("50", m) for _, m in GOOD], [], "same speed"),
    (["rpm", "mu"], GOOD[:5] + [("-60", "0.3")], [], "negative speed"),
    (["rpm", "mu", "weight"], [(v, m, "-1") for v, m in GOOD], [], "weight"),
    (["rpm", "mu"], [(v, str(0.3 + 0.0004 * float(v) / 10)) for v, _ in GOOD], [], "no Stribeck drop"),
    (["rpm", "mu"], GOOD, ["--fix", "mu=1"], "not a Stribeck parameter"),
    (["rpm[furlong]", "mu"], GOOD, [], "unknown speed unit"),
])
def test_bad_data_exit_2_with_what_is_wrong(tmp_path, capsys, header, rows, fix, message):
    path = _write(tmp_path / "bad.csv", header, rows)
    assert main(["fit-friction", str(path), *fix, "--output-dir", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert message in err, err
    assert not (tmp_path / "o" / "friction_fit.json").exists()


def test_an_empty_or_missing_file_exits_2(tmp_path, capsys):
    (tmp_path / "empty.csv").write_text("")
    assert main(["fit-friction", str(tmp_path / "empty.csv")]) == 2
    assert "empty file" in capsys.readouterr().err
    assert main(["fit-friction", str(tmp_path / "nope.csv")]) == 2
    assert "no input file" in capsys.readouterr().err


def test_a_fit_that_does_not_converge_is_a_usage_error(monkeypatch):
    import scipy.optimize

    real = scipy.optimize.least_squares

    def stalls(*a, **k):
        r = real(*a, **{**k, "max_nfev": 1})
        return r

    monkeypatch.setattr(scipy.optimize, "least_squares", stalls)
    with pytest.raises(UsageError, match="did not converge"):
        ff.fit_stribeck(ff.sample_paper_curve(n=100, noise=0.006, seed=1, p=DEFAULT))


# --------------------------------------------------------------------------- the user's brake

@pytest.mark.parametrize("setting, said", [
    ("m1=0.5", ["--set m1: fit-friction does not use m1", "reads only R_E"]),
    ("mu_c=0.2", ["--set mu_c: fit-friction estimates mu_c", "--fix mu_c=VALUE"])])
def test_a_set_the_fit_would_drop_or_replace_is_refused(tmp_path, capsys, setting, said):
    """A --set value fit-friction does not use (m1) would be dropped, one it estimates (mu_c)
    replaced by the fitted value: both exit 2 naming it, before anything is written."""
    data = _csv_of(ff.sample_paper_curve(n=100, noise=0.006, seed=5, p=DEFAULT), tmp_path / "mu.csv")
    out = tmp_path / "o"
    assert main(["fit-friction", str(data), "--set", setting, "--fix", "delta=1",
                 "--output-dir", str(out)]) == 2
    err = capsys.readouterr().err
    assert all(s in err for s in said), err
    assert not out.exists()


def test_slip_data_write_the_R_E_they_were_converted_with(tmp_path, capsys):
    """omega_s fitted from slip[m/s] holds at the R_E used to convert them: friction.ssv
    carries that R_E (else --parameters friction.ssv runs the paper's 0.118 m and the
    Stribeck slip speed changes), and the console says so; from rpm with the paper's R_E,
    friction.ssv carries only the friction law."""
    d = ff.sample_paper_curve(n=200, noise=0.006, seed=9, p=DEFAULT)
    out = tmp_path / "slip"
    assert main(["fit-friction", str(_csv_of(d, tmp_path / "s.csv", slip=True, R_E=0.15)), "--set",
                 "R_E=0.15", "--fix", "delta=1", "--output-dir", str(out)]) == 0
    assert "and R_E = 0.15 m (the slip speeds" in capsys.readouterr().out
    back = read_ssv(out / "friction.ssv")
    assert back["R_E"] == 0.15 and set(back) == set(ff.NAMES) | {"R_E"}
    assert json.loads((out / "friction_fit.json").read_text())["parameter_set"] == back
    assert main(["fit-friction", str(_csv_of(d, tmp_path / "r.csv")), "--fix", "delta=1",
                 "--output-dir", str(tmp_path / "rpm")]) == 0
    assert set(read_ssv(tmp_path / "rpm" / "friction.ssv")) == set(ff.NAMES)


def test_the_brake_s_own_friction_values_replaced_by_the_fit_are_said(tmp_path, capsys):
    from harness.parameter_sets import write_ssv

    ssv = write_ssv({"mu_c": 0.3, "k2": 8e5}, tmp_path / "mine.ssv")
    data = _csv_of(ff.sample_paper_curve(n=100, noise=0.006, seed=5, p=DEFAULT), tmp_path / "mu.csv")
    assert main(["fit-friction", str(data), "--parameters", str(ssv), "--fix", "delta=1",
                 "--output-dir", str(tmp_path / "o")]) == 0
    out = capsys.readouterr().out
    assert f"note: mu_c = 0.3 of {ssv} is replaced by the fitted" in out


@pytest.mark.parametrize("fix, said", [
    ("mu_c=27", ["--fix mu_c", "did you mean percent"]),
    ("omega_s=257.76", ["omega_s = 257.76 rad/s", "rpm given as rad/s?"]),
    ("delta=0.1", ["delta = 0.1", "Stribeck exponent"])])
def test_fix_values_are_checked_before_the_fit(tmp_path, capsys, monkeypatch, fix, said):
    """A --fix value in the wrong unit (percent, rpm) is exit 2 naming the parameter and the
    likely slip, before any fit and with nothing written."""
    data = _csv_of(ff.sample_paper_curve(n=100, noise=0.006, seed=5, p=DEFAULT), tmp_path / "mu.csv")
    monkeypatch.setattr(ff, "fit_stribeck", lambda *a, **k: pytest.fail("fitted"))
    out = tmp_path / "o"
    assert main(["fit-friction", str(data), "--fix", fix, "--output-dir", str(out)]) == 2
    err = capsys.readouterr().err
    assert all(s in err for s in said), err
    assert not out.exists()


def test_the_fix_check_leaves_out_what_depends_on_the_free_parameters():
    """mu_c = 1.1 is plausible with the fit's delta_mu still to come; with delta_mu fixed at
    the paper's 0.145 the static friction 1.245 is not."""
    ff.check_fix({"mu_c": 1.1}, DEFAULT)
    with pytest.raises(UsageError, match="mu_c \\+ delta_mu"):
        ff.check_fix({"mu_c": 1.1, "delta_mu": DEFAULT.delta_mu}, DEFAULT)
