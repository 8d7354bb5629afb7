"""Issue 23: one rule for 0 rpm in every verb, words instead of nan/0.0, and messages chosen
from the data rather than from a numerical outcome near a singularity."""
from __future__ import annotations

import math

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


# --------------------------------------------------------------------------- words

def _drag_point(rpm, growth):
    from harness.analysis import braking

    return braking.DragPoint(rpm=rpm, growth=growth, linear_growth=-1.0, n_unstable=0,
                             frequency=78.0, rms_late=0.1, stick_fraction=0.0)


def test_a_drag_sweep_of_a_brake_stable_at_every_speed_says_so_in_words():
    """drag printed "changes sign at nan rpm; eigenvalue critical speed 0.0 rpm; difference
    +nan %" for a brake stable at every speed."""
    from harness.analysis import braking
    from harness.analysis.boundary import critical_speed

    F = 300.0  # the paper's brake is stable at every speed below its ~488 N
    crit = critical_speed(F, p=DEFAULT)
    assert crit == 0.0
    s = braking.DragSweep(pressure=F / DEFAULT.A_piston, clamp_force=F,
                          points=[_drag_point(25.0, -3.0), _drag_point(250.0, -2.0)],
                          onset_rpm=float("nan"), critical_rpm=crit, params=DEFAULT)
    text = s.summary()
    assert "nan" not in text and "speed 0.0" not in text and "difference" not in text
    assert "no onset within the drags" in text
    assert "stable at every speed up to 10000 rpm: no eigenvalue critical speed" in text


def test_a_brake_stable_at_vanishing_speed_but_unstable_in_a_band_is_not_called_stable():
    """With delta > 1 the friction slope vanishes at zero speed: boundary's critical speed is
    0.0 although a band of speeds is unstable; the words say so."""
    from harness.analysis import braking
    from harness.analysis.boundary import critical_speed

    p = DEFAULT.with_values(delta=2.0)
    F = 1500.0
    assert critical_speed(F, p=p) == 0.0
    band = braking.unstable_band(F, p)
    assert band is not None and band[0] > 0.0
    text = braking.critical_speed_words(0.0, F, p)
    assert "unstable from about" in text and "stable at every speed" not in text


def test_critical_force_words():
    from harness.analysis import braking

    assert braking.critical_force_words(488.123) == "critical force 488.123 N"
    assert "no critical force" in braking.critical_force_words(float("inf"))
    assert "already at 0 N" in braking.critical_force_words(0.0)


def _closed_loop_result(t, a, w):
    res = np.zeros(len(t), dtype=[("time", float), ("a_y1", float), ("disc_speed", float)])
    res["time"], res["a_y1"], res["disc_speed"] = t, a, w
    return res


def test_an_onset_after_the_disc_stopped_is_not_an_onset():
    """vehicle --stop-time 2.5 printed an onset at t = 2.270 s with the disc at 0.0 rpm."""
    from harness.simulation import closed_loop

    t = np.linspace(0.0, 2.5, 25001)
    w = np.maximum(10.0 * (1.0 - t / 2.0), 0.0)  # the disc stops at t = 2 s
    env = np.where(t < 2.1, np.exp(-2.0 * t), np.exp(-2.0 * 2.1 + 8.0 * (t - 2.1)))
    res = _closed_loop_result(t, env * np.sin(2 * np.pi * 78.0 * t), w)
    t_on, rpm, _ = closed_loop.onset(res, DEFAULT)
    assert math.isnan(t_on) and math.isnan(rpm)
    text = closed_loop.onset_words(res, DEFAULT)
    assert "no onset while the disc turned" in text and "t = 2.000 s" in text
    assert "nan" not in text
    # a fast growth after the stop turns the 0.3 s slope positive at t = 1.93 s, while the
    # disc still turns at 0.3 rad/s: that slope is fitted to data after the stop, no onset
    env = np.where(t < 2.05, np.exp(-2.0 * t), np.exp(-2.0 * 2.05 + 40.0 * (t - 2.05)))
    fast = _closed_loop_result(t, env * np.sin(2 * np.pi * 78.0 * t), w)
    assert math.isnan(closed_loop.onset(fast, DEFAULT)[0])
    # the same growth while the disc still turns is an onset
    res["disc_speed"] = 10.0
    t_on, rpm, _ = closed_loop.onset(res, DEFAULT)
    assert 2.0 < t_on < 2.3 and rpm > 0
    assert "vibration starts to grow at t = 2." in closed_loop.onset_words(res, DEFAULT)


def test_no_growth_in_a_run_is_no_onset_in_words():
    """vehicle printed "vibration starts to grow at t = nan s"."""
    from harness.simulation import closed_loop

    t = np.linspace(0.0, 2.0, 20001)
    res = _closed_loop_result(t, np.exp(-2.0 * t) * np.sin(2 * np.pi * 78.0 * t),
                              np.full(t.size, 10.0))
    text = closed_loop.onset_words(res, DEFAULT.with_values(c6=2000.0))
    assert text.startswith("no onset within the run (0 to 2 s)")
    assert "nan" not in text


def test_sensitivity_says_there_is_no_critical_speed_in_words_and_json(tmp_path, capsys):
    """sensitivity printed "critical speed 0 rpm" (and nan elasticities) for a clamp force at
    which the brake is stable at every speed; its JSON held 0.0."""
    import json

    from harness.cli import main

    out = tmp_path / "s"
    assert main(["sensitivity", "--force", "300", "--rpm", "100", "--output-dir", str(out)]) == 0
    text = capsys.readouterr().out
    assert "stable at every speed up to 10000 rpm: no critical speed" in text
    assert "nan" not in text and "critical speed 0 rpm" not in text
    data = json.loads((out / "sensitivity.json").read_text())
    assert data["critical_speed"] is None
    assert data["critical_speed_reason"] == "stable at every speed up to 10000 rpm: no critical speed"
    assert data["critical_force"] > 0 and "critical_force_reason" not in data
    assert "NaN" not in (out / "sensitivity.json").read_text()


def test_an_exactly_undetermined_direction_has_condition_number_inf_on_any_blas(monkeypatch):
    """Force observations do not involve A_piston: J's A_piston column is 0 and the exact
    answer is an infinite condition number. Another BLAS may give the zero singular value as
    1e-17 of the largest instead of 0 (simulated here): still inf, not 1e17."""
    import math

    from harness.analysis import boundary
    from harness.analysis import calibration as C

    real_svd = np.linalg.svd

    def other_blas(a, *args, **kw):
        U, S, Vt = real_svd(a, *args, **kw)
        S = S.copy()
        if S.size > 1:
            S[-1] = max(S[-1], 1e-17 * S[0])
        return U, S, Vt

    rpm = 83.41
    fc = boundary.critical_force(rpm, 2, p=DEFAULT)
    obs = [C.Observation(1, rpm, True, force=1.2 * fc), C.Observation(2, rpm, False, force=0.7 * fc)]
    values = {"A_piston": 3.6e-4, "delta_mu": DEFAULT.delta_mu}
    sp = C.make_space(list(values), {}, DEFAULT)
    p = DEFAULT.with_values(**values)
    cal = C.Calibration(sp, obs, dict(values), p, [C.predict(p, o) for o in obs],
                        [True, True], [None, None], [None, None], [], [], 0.1)
    monkeypatch.setattr(np.linalg, "svd", other_blas)
    out = C.identifiability(cal)
    assert out["condition_number"] == math.inf
    assert len(out["undetermined"]) == 1


def test_calibrate_says_there_is_no_critical_force_instead_of_0_n_and_inf_margin():
    """An undamped brake is unstable already at 0 N: calibrate printed "F_crit = 0.0 N,
    margin +inf"."""
    from harness.analysis import calibration as C

    undamped = DEFAULT.with_values(c1=0.0, c2=0.0, c3=0.0, c4=0.0, c5=0.0, c6=0.0)
    obs = [C.Observation(1, 25.0, True, pressure=1.0e6)]
    sp = C.make_space(["delta_mu"], {}, undamped)
    preds = [C.predict(undamped, o) for o in obs]
    assert preds[0].critical_force == 0.0
    cal = C.Calibration(sp, obs, {"delta_mu": DEFAULT.delta_mu}, undamped, preds, [True],
                        [None], [None], [], [], 1.0)
    text = "\n".join(C.describe(cal))
    assert "unstable already at 0 N: no critical force, so no margin" in text
    assert "inf" not in text and "F_crit = 0.0" not in text


def test_drag_prints_no_nan_for_a_drag_without_vibration(tmp_path, capsys, monkeypatch):
    """A drag whose a_y1 never moves has no envelope growth (nan): said as n/a; with the
    sweep's summary in words."""
    import contextlib

    from harness.analysis import braking
    from harness.cli import main
    from harness.commands import drag
    from harness.presentation import stop_and_drag
    from harness.simulation import fmu as fmu_module

    def sweep(runner, pressure, rpms, duration, output_interval, p, settings):
        pts = [_drag_point(r, float("nan")) for r in rpms]
        F = pressure * p.A_piston
        return braking.DragSweep(pressure=pressure, clamp_force=F, points=pts,
                                 onset_rpm=float("nan"),
                                 critical_rpm=braking.critical_speed(F, p=p), params=p)

    monkeypatch.setattr(braking, "run_drag_sweep", sweep)
    # the verb imports its work when it runs (start-up stays light): patched where it lives
    monkeypatch.setattr(fmu_module, "FMURunner", lambda fmu: contextlib.nullcontext())
    monkeypatch.setattr(drag.options, "fmu_path", lambda args: tmp_path / "x.fmu")
    monkeypatch.setattr(stop_and_drag, "write_drag_files", lambda s, out, **kw: [])
    assert main(["drag", "--pressure", "0.5", "--speeds", "50,100",
                 "--output-dir", str(tmp_path / "d")]) == 0
    out = capsys.readouterr().out
    assert "nan" not in out
    assert out.count("envelope growth n/a (no vibration to measure)") == 2
    assert "stable at every speed up to 10000 rpm: no eigenvalue critical speed" in out


def test_stability_prints_no_inf_critical_force(tmp_path, capsys):
    """Without a Stribeck drop no force is unstable: stability printed "n>=2: inf N"."""
    from harness.cli import main

    main(["stability", "--speeds", "25", "--forces", "500", "--set", "delta_mu=0",
          "--allow-implausible", "--output-dir", str(tmp_path / "s")])
    line = [x for x in capsys.readouterr().out.splitlines() if "critical force at" in x][0]
    assert "inf" not in line and "n>=2: none up to 1e+07 N" in line
