"""Issue 23: one rule for 0 rpm in every verb, words instead of nan/0.0, and messages chosen
from the data rather than from a numerical outcome near a singularity."""
from __future__ import annotations

import numpy as np
import pytest

from discbrake7dof.physics import DEFAULT, RPM

from harness.analysis import friction_fit as ff
from harness.errors import UsageError


# --------------------------------------------------------------------------- section 6

def _rising(n=20):
    v = np.arange(n) * 10.0 * RPM
    return ff.FrictionData(v, 0.3 + 0.0004 * np.arange(n), np.ones(n), "rpm", DEFAULT.R_E)


def test_no_stribeck_drop_is_decided_from_the_data_before_any_fit(monkeypatch):
    """Friction rising with speed: "no Stribeck drop", whatever the fit would do (here the
    fit is not even run: any floating-point path of it is out of the decision)."""
    import scipy.optimize

    def no_fit(*a, **k):
        raise AssertionError("the fit ran before the data were checked")

    monkeypatch.setattr(scipy.optimize, "least_squares", no_fit)
    with pytest.raises(UsageError, match="no Stribeck drop"):
        ff.fit_stribeck(_rising())
    with pytest.raises(UsageError, match="no Stribeck drop"):
        ff.fit_stribeck(_rising(), {"delta": 1.0})


def test_flat_friction_has_no_stribeck_drop_and_a_real_drop_passes_the_check():
    n = 20
    flat = ff.FrictionData(np.arange(n) * 1.0, np.full(n, 0.4), np.ones(n), "rpm", DEFAULT.R_E)
    with pytest.raises(UsageError, match="no Stribeck drop"):
        ff.check_drop(flat)
    ff.check_drop(ff.sample_paper_curve(n=200, noise=0.006, seed=3, p=DEFAULT))


def test_the_drop_check_weighs_the_points():
    """Rising data whose low-speed points weigh heavily still rise: the weighted means."""
    v = np.array([1.0, 2.0, 3.0, 4.0])
    mu = np.array([0.40, 0.30, 0.35, 0.36])
    # unweighted: low mean 0.35 < high mean 0.355: no drop; weighting the first point 3x: a drop
    with pytest.raises(UsageError, match="no Stribeck drop"):
        ff.check_drop(ff.FrictionData(v, mu, np.ones(4), "rpm", DEFAULT.R_E))
    ff.check_drop(ff.FrictionData(v, mu, np.array([3.0, 1, 1, 1]), "rpm", DEFAULT.R_E))
