"""uncertainty --covariance: a user's own friction fit, sampled with its correlations."""
from __future__ import annotations

import json

import numpy as np
import pytest

from discbrake7dof.physics import DEFAULT
from harness.analysis import uncertainty as unc
from harness.cli import main
from harness.errors import UsageError

NAMES = ["mu_c", "delta_mu", "omega_s", "delta"]


def _fit(tmp_path, rho=0.9, name="fit.json"):
    sd = np.array([0.003, 0.0025, 1.0, 0.05])
    corr = np.eye(4)
    corr[0, 1] = corr[1, 0] = -rho            # mu_c and delta_mu strongly anti-correlated
    corr[1, 2] = corr[2, 1] = 0.3 * rho
    cov = corr * np.outer(sd, sd)
    data = {"parameters": {"mu_c": 0.28, "delta_mu": 0.15, "omega_s": 26.0, "delta": 1.2},
            "std_errors": dict(zip(NAMES, sd)),
            "covariance": {"names": NAMES, "matrix": cov.tolist()}}
    path = tmp_path / name
    path.write_text(json.dumps(data))
    return path, cov


def test_draws_have_the_fit_s_covariance(tmp_path):
    path, cov = _fit(tmp_path)
    fitted, c3, names = unc.read_covariance(path)
    assert names == unc.FIT_PARAMETERS and fitted["mu_c"] == 0.28
    assert np.array_equal(c3, cov[:3, :3])  # delta is marginalized out: its sub-matrix
    base = DEFAULT.with_values(**fitted)
    s = unc.draw_samples(40_000, 7, unc.parse_spread(None), base, covariance=c3)
    X = np.column_stack([s.values[n] for n in unc.FIT_PARAMETERS])
    assert np.allclose(X.mean(axis=0), [0.28, 0.15, 26.0], rtol=2e-3)
    emp = np.cov(X, rowvar=False)
    scale = np.sqrt(np.outer(np.diag(c3), np.diag(c3)))
    assert np.all(np.abs(emp - c3) / scale < 0.03)  # every correlation within 0.03
    r = emp[0, 1] / np.sqrt(emp[0, 0] * emp[1, 1])
    assert r == pytest.approx(-0.9, abs=0.01)
    # without the covariance the same seed gives independent draws
    ind = unc.draw_samples(40_000, 7, unc.parse_spread(None), base)
    r0 = np.corrcoef(ind.values["mu_c"], ind.values["delta_mu"])[0, 1]
    assert abs(r0) < 0.02


def test_a_parameter_not_varied_stays_at_its_value(tmp_path):
    path, _ = _fit(tmp_path)
    _, c3, _ = unc.read_covariance(path)
    s = unc.draw_samples(1000, 1, unc.parse_spread(None, vary=("delta_mu",)), DEFAULT, covariance=c3)
    assert np.all(s.values["mu_c"] == DEFAULT.mu_c) and np.std(s.values["delta_mu"]) > 0


def test_the_verb_samples_the_fit(tmp_path, capsys):
    path, _ = _fit(tmp_path)
    out = tmp_path / "u"
    assert main(["uncertainty", "--samples", "400", "--scheduler", "serial", "--forces",
                 "600:900:4", "--speeds", "100,150", "--covariance", str(path),
                 "--output-dir", str(out), "--no-plot"]) == 0
    assert (out / "probability.csv").is_file()
    assert main(["uncertainty", "--covariance", str(path), "--spread", "2", "--output-dir",
                 str(tmp_path / "v")]) == 2
    assert "use one" in capsys.readouterr().err


@pytest.mark.parametrize("content, message", [
    ("{}", "not a friction fit"),
    ('{"parameters": {}, "covariance": {"names": ["mu_c"], "matrix": [[1, 2]]}}', "1x1"),
    ('{"parameters": {}, "covariance": {"names": ["k2"], "matrix": [[1]]}}', "none of"),
    ('{"parameters": {}, "covariance": {"names": ["mu_c", "delta_mu"], '
     '"matrix": [[1, 2], [2, 1]]}}', "not positive semi-definite"),
    ('{"parameters": {}, "covariance": {"names": ["mu_c", "delta_mu"], '
     '"matrix": [[1, 0.1], [0.2, 1]]}}', "not symmetric"),
])
def test_bad_covariance_files_are_refused(tmp_path, content, message):
    path = tmp_path / "bad.json"
    path.write_text(content)
    with pytest.raises(UsageError, match=message):
        unc.read_covariance(path)
