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


# --------------------------------------------------------------------------- 0 rpm

def test_modes_at_zero_speed_is_the_stuck_brake_as_stability_says(tmp_path, capsys):
    """`modes --pressure 3 --rpm 0` gave 2 unstable eigenvalues (+1.18 1/s, the sliding limit)
    where stability gives the stuck brake, stable: now the same answer, from one rule."""
    import json

    from harness.analysis import linear, modes as M
    from harness.cli import main

    F = 3e6 * DEFAULT.A_piston
    pt = M.analyse(F, 0.0, DEFAULT)
    spec = linear.spectrum(F, 0.0, DEFAULT)
    assert pt.stuck and len(pt.modes) == 10
    assert pt.n_unstable == spec.n_unstable == 0
    assert pt.growth_rate == pytest.approx(spec.growth_rate, rel=1e-12)
    assert sorted(m.eigenvalue.real for m in pt.modes) == pytest.approx(
        sorted(linear.stuck_eigenvalues(F, DEFAULT).real), rel=1e-10)
    for m in pt.modes:  # the held DOFs y1, y2 do not move in a stuck mode
        assert m.magnitude[0] == 0.0 and m.magnitude[1] == 0.0
        assert np.linalg.norm(m.vector) == pytest.approx(1.0)
    # just above 0 rpm the brake slides and the sliding modes are back (14, unstable here)
    slide = M.analyse(F, 1e-6, DEFAULT)
    assert not slide.stuck and len(slide.modes) == 14 and slide.n_unstable > 0
    # F = 0 at 0 rpm: nothing presses the linings, no friction: 14 modes, no stuck brake
    assert len(M.analyse(0.0, 0.0, DEFAULT).modes) == 14
    assert main(["modes", "--pressure", "3", "--rpm", "0", "--no-animation",
                 "--output-dir", str(tmp_path / "m")]) == 0
    out = capsys.readouterr().out
    assert "0 unstable eigenvalue(s)" in out and "linings stick" in out
    pts = json.loads((tmp_path / "m" / "modes.json").read_text())["points"]
    assert pts[0]["stuck"] is True and len(pts[0]["eigenvalues"]) == 10


def test_the_growth_rate_at_a_point_follows_the_same_rule():
    from harness.analysis import linear

    F = 3e6 * DEFAULT.A_piston
    assert linear.growth_rate(F, 0.0, DEFAULT) == pytest.approx(
        linear.spectrum(F, 0.0, DEFAULT).growth_rate, rel=1e-12)
    assert linear.growth_rate(F, 0.0, DEFAULT) < 0.0
    assert linear.growth_rate(F, 10.0, DEFAULT) == pytest.approx(
        linear.spectrum(F, 10.0, DEFAULT).growth_rate, rel=1e-12)


def test_sensitivity_at_zero_speed_says_the_brake_is_stuck_and_stable():
    from harness.analysis import sensitivity as S

    with pytest.raises(UsageError, match="linings stick.*stable"):
        S.at_point(3e6 * DEFAULT.A_piston, 0.0, DEFAULT)
