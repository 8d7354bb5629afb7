"""The braking-stop analysis, the operating point and the SSP system description, without an FMU.

Covers harness/analysis/braking.py (stop input signals, onset search, stops and drag sweeps
run through a stub runner that returns synthetic a_y1 signals of known envelope growth),
harness/operating_point.py (force/pressure/speed resolution, .ssv and override precedence,
start values) and harness/simulation/ssp.py (the SSD written and parsed back with
xml.etree, the archive, parameter bindings, the checks of validate_ssp on tiny FMUs that
hold only a modelDescription.xml). This is the fast tier of the `outside` mutation suite
(benchmarks/mutation_score.py --suite outside).
"""
from __future__ import annotations

import math
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np
import pytest

from discbrake7dof.physics import DEFAULT as PAPER

from harness.analysis import braking, linear
from harness.errors import UsageError
from harness.operating_point import (OperatingPoint, parameter_changes, parameter_start_values,
                                     parameters_from, split_overrides)
from harness.parameter_sets import write_ssv
from harness.simulation import ssp

RPM = math.pi / 30.0  # rad/s per rpm, by hand
KMH = 1.0 / 3.6       # m/s per km/h
R_ROLL = 0.318        # the paper's rolling radius [m]
#: a brake other than the paper's: a larger piston (the stop's force must follow it)
USER = PAPER.with_values(A_piston=4.5e-4, k2=8.0e5)


# =========================================================================== helpers

class StubRunner:
    """Stands in for FMURunner: records every run() call and returns make(start, kwargs)."""

    def __init__(self, make):
        self.make = make
        self.calls = []

    def run(self, start, **kwargs):
        self.calls.append((dict(start), kwargs))
        return self.make(start, kwargs)


def n_unstable(F, rpm, p):
    """Eigenvalues with a positive real part, straight from linear.eigenvalues."""
    return int(np.sum(linear.eigenvalues(F, rpm * RPM, p).real > 1e-9))


# =========================================================================== braking: inputs

def test_stop_signals_hold_pressure_and_fall_linearly_from_the_wheel_speed():
    """Guards against a wrong initial disc speed (v / r) or a ramp that does not end at rest."""
    s = braking.stop_signals(2.0e6, 36.0, 2.0, 0.25)
    assert s.dtype.names == ("time", "brake_pressure", "disc_speed")
    assert s["time"].tolist() == [0.0, 2.0]
    assert s["brake_pressure"].tolist() == [2.0e6, 2.0e6]
    assert s["disc_speed"][0] == pytest.approx(10.0 / 0.25, rel=1e-12)  # 36 km/h = 10 m/s
    assert s["disc_speed"][1] == 0.0


def test_stop_signals_defaults_are_the_papers_dynamometer_stop():
    """Guards against changed defaults: 2 MPa, 50 km/h, 3 s, r = 0.318 m."""
    s = braking.stop_signals()
    assert s["time"].tolist() == [0.0, 3.0]
    assert s["brake_pressure"].tolist() == [2.0e6, 2.0e6]
    assert s["disc_speed"][0] == pytest.approx(50.0 * KMH / R_ROLL, rel=1e-12)


def test_stop_signals_hold_the_disc_at_rest_until_stop_time():
    """Guards against a missing hold row after the stop (or one added when stop_time = duration)."""
    s = braking.stop_signals(1.0e6, 50.0, 2.0, R_ROLL, stop_time=2.5)
    assert s["time"].tolist() == [0.0, 2.0, 2.5]
    assert s["disc_speed"][1:].tolist() == [0.0, 0.0]
    assert s["brake_pressure"][2] == 1.0e6
    assert len(braking.stop_signals(1.0e6, 50.0, 2.0, R_ROLL, stop_time=2.0)) == 2


def test_stop_time_before_the_end_of_the_stop_is_refused():
    """Guards against a stop silently cut short."""
    with pytest.raises(UsageError, match=r"stop_time 1\.5 must not be before the end of the stop 2\.0"):
        braking.stop_signals(1.0e6, 50.0, 2.0, R_ROLL, stop_time=1.5)


@pytest.mark.parametrize("name, args", [
    ("pressure", (0.0, 50.0, 3.0, R_ROLL)), ("pressure", (math.nan, 50.0, 3.0, R_ROLL)),
    ("v0_kmh", (2e6, -1.0, 3.0, R_ROLL)), ("v0_kmh", (2e6, math.inf, 3.0, R_ROLL)),
    ("duration", (2e6, 50.0, 0.0, R_ROLL)), ("rolling_radius", (2e6, 50.0, 3.0, 0.0)),
    ("rolling_radius", (2e6, 50.0, 3.0, -0.3)),
])
def test_stop_signals_refuse_non_positive_or_non_finite_inputs(name, args):
    """Guards against a stop at zero/negative/nan pressure, speed, duration or radius."""
    with pytest.raises(UsageError, match=rf"^{name} must be finite and > 0, got "):
        braking.stop_signals(*args)


# =========================================================================== braking: onset

def test_first_upward_crossing_interpolates_linearly():
    """Guards against a wrong interpolation formula: y from -1 to 3 over [1, 2] crosses at 1.25."""
    assert braking.first_upward_crossing([0.0, 1.0, 2.0], [-2.0, -1.0, 3.0]) == pytest.approx(1.25)


def test_first_upward_crossing_ignores_downward_crossings_and_takes_the_first_upward():
    """Guards against taking a downward crossing, or the last upward one instead of the first."""
    x = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]
    y = [1.0, -1.0, 1.0, -1.0, 3.0, 5.0]
    assert braking.first_upward_crossing(x, y) == pytest.approx(1.5)


def test_first_upward_crossing_skips_points_before_after():
    """Guards against an onset found in the start-up transient."""
    x = [0.0, 1.0, 2.0, 3.0, 4.0]
    y = [-1.0, 1.0, -1.0, -1.0, 1.0]
    assert braking.first_upward_crossing(x, y, after=0.5) == pytest.approx(3.5)
    # the interval starting at `after` itself still counts
    assert braking.first_upward_crossing(x, y, after=0.0) == pytest.approx(0.5)


def test_first_upward_crossing_counts_a_landing_on_zero_but_not_a_start_at_zero():
    """Guards against the crossing test y[k] < 0 <= y[k+1] losing or gaining its equalities."""
    assert braking.first_upward_crossing([0.0, 1.0, 2.0], [-1.0, 0.0, 1.0]) == 1.0
    # starts at zero then rises: no crossing from below
    assert math.isnan(braking.first_upward_crossing([0.0, 1.0], [0.0, 1.0]))


def test_first_upward_crossing_without_one_is_nan():
    """Guards against a made-up onset when the growth rate never turns positive."""
    assert math.isnan(braking.first_upward_crossing([0.0, 1.0, 2.0], [-1.0, -0.5, -0.1]))
    assert math.isnan(braking.first_upward_crossing([0.0, 1.0, 2.0], [-1.0, 1.0, 2.0], after=1.5))


def test_speed_at_falls_linearly_and_stays_at_rest():
    """Guards against a speed profile that goes negative after the stop or is not linear."""
    assert braking.speed_at(0.0, 400.0, 4.0) == 400.0
    assert braking.speed_at(1.0, 400.0, 4.0) == pytest.approx(300.0)
    assert braking.speed_at(4.0, 400.0, 4.0) == 0.0
    assert braking.speed_at(5.0, 400.0, 4.0) == 0.0


# =========================================================================== braking: results

def _stop_result(onset_rpm=150.0, critical_rpm=125.0):
    return braking.StopResult(pressure=2.0e6, clamp_force=720.0, v0_kmh=50.0, duration=3.0,
                              rolling_radius=R_ROLL, result=None, env_t=None, env_growth=None,
                              onset_time=1.2345, onset_rpm=onset_rpm, critical_rpm=critical_rpm)


def test_stop_result_speeds_in_kmh_use_its_rolling_radius():
    """Guards against km/h from rpm with the wrong radius or conversion."""
    r = _stop_result()
    r.rolling_radius = 0.25
    assert r.onset_kmh == pytest.approx(150.0 * RPM * 0.25 * 3.6, rel=1e-12)
    assert r.critical_kmh == pytest.approx(125.0 * RPM * 0.25 * 3.6, rel=1e-12)


def test_stop_summary_reads_the_onset_against_the_critical_speed():
    """Guards against a wrong relative difference (onset - critical) / critical or wrong units."""
    # 150 rpm at 0.318 m: 150 pi/30 * 0.318 * 3.6 = 17.98 km/h; 125 rpm: 14.99 km/h; +20 %
    assert _stop_result().summary() == (
        "stop 2 MPa (F = 720 N) from 50 km/h in 3 s: vibration starts to grow at 150.0 rpm "
        "(18.0 km/h, t = 1.234 s); eigenvalue critical speed 125.0 rpm (15.0 km/h); "
        "difference +20.0 %")


def test_summaries_give_the_pressure_in_mpa_to_six_digits():
    """Guards against a pressure divided by anything but 1e6 Pa/MPa (1000015.1 Pa = 1.00002 MPa;
    at six digits a divisor off by one part in 1e6 shows as 1.00001)."""
    r = _stop_result()
    r.pressure = 1000015.1
    assert r.summary().startswith("stop 1.00002 MPa (F = 720 N)")
    s = braking.DragSweep(pressure=1000015.1, clamp_force=360.0, points=[], onset_rpm=90.0,
                          critical_rpm=100.0, params=PAPER)
    assert s.summary().startswith("drag sweep 1.00002 MPa (F = 360 N)")


@pytest.mark.parametrize("onset, critical, words", [
    (math.nan, 125.0, "no onset within the stop"),
    (150.0, 0.0, "stable at vanishing speed: no eigenvalue critical speed"),
    (150.0, math.inf, "unstable at every speed up to 10000 rpm: no eigenvalue critical speed")])
def test_stop_summary_has_no_difference_without_a_finite_onset_and_critical_speed(onset, critical,
                                                                                   words):
    """Guards against a difference computed against 0 rpm, infinity or a missing onset, and
    against nan or 0.0 rpm printed for what is not a speed (issue 23)."""
    text = _stop_result(onset, critical).summary()
    assert "difference" not in text and "nan" not in text and "speed 0.0" not in text
    assert words in text


def test_drag_sweep_summary_reads_the_onset_against_the_critical_speed():
    """Guards against a wrong relative difference in the drag summary."""
    s = braking.DragSweep(pressure=1.5e6, clamp_force=540.0, points=[], onset_rpm=90.0,
                          critical_rpm=100.0, params=PAPER)
    assert s.summary() == ("drag sweep 1.5 MPa (F = 540 N): envelope growth changes sign at "
                           "90.0 rpm; eigenvalue critical speed 100.0 rpm; difference -10.0 %")
    for onset, crit in ((math.nan, 100.0), (90.0, 0.0), (90.0, math.inf)):
        s.onset_rpm, s.critical_rpm = onset, crit
        text = s.summary()
        assert "difference" not in text and "nan" not in text and "speed 0.0" not in text


# --------------------------------------------------------------------------- run_stop

#: the stub stop's log-envelope s(t) = -(G P / 2 pi) cos(2 pi (t - T0) / P): its slope
#: G sin(2 pi (t - T0) / P) crosses zero upwards at T0 + k P; a least-squares slope over a
#: symmetric span of a sinusoid is proportional to its slope at the centre, so the smoothed
#: envelope growth crosses zero at the same times (0.252 s, in the transient; 1.052 s; 1.852 s)
G, P, T0, F_CARRIER = 10.0, 0.8, 0.252, 200.0


def _stop_signal(start, kw):
    dt = kw["output_interval"]
    t = np.arange(0.0, kw["stop_time"] + dt / 2, dt)
    s = -(G * P / (2 * math.pi)) * np.cos(2 * math.pi * (t - T0) / P)
    return {"time": t, "a_y1": np.exp(s) * np.sin(2 * math.pi * F_CARRIER * t)}


def test_run_stop_passes_the_brake_the_stop_and_the_settings_to_the_runner():
    """Guards against an FMU run of another brake, stop or output set than the analysis sees."""
    runner = StubRunner(_stop_signal)
    braking.run_stop(runner, p=USER, settings={"max_step": 5e-5})
    (start, kw), = runner.calls
    assert start == {**{n: float(v) for n, v in USER.as_dict().items()}, "max_step": 5e-5}
    assert start["A_piston"] == 4.5e-4 and start["k2"] == 8.0e5
    assert kw["stop_time"] == 3.0 and kw["output_interval"] == 1e-4
    assert kw["steps_per_output"] == 1
    assert kw["outputs"] == braking.STOP_OUTPUTS
    sig = kw["input_signals"]
    assert sig["time"].tolist() == [0.0, 3.0] and sig["brake_pressure"].tolist() == [2e6, 2e6]
    assert sig["disc_speed"].tolist() == pytest.approx([50.0 * KMH / R_ROLL, 0.0], rel=1e-12)


def test_run_stop_passes_its_arguments_through():
    """Guards against a stop run at the defaults whatever the caller gave."""
    runner = StubRunner(_stop_signal)
    braking.run_stop(runner, 1.5e6, 40.0, 2.5, 0.3, 2e-4, p=PAPER, steps_per_output=3)
    (start, kw), = runner.calls
    assert "max_step" not in start
    assert kw["stop_time"] == 2.5 and kw["output_interval"] == 2e-4 and kw["steps_per_output"] == 3
    sig = kw["input_signals"]
    assert sig["time"].tolist() == [0.0, 2.5] and sig["brake_pressure"][0] == 1.5e6
    assert sig["disc_speed"][0] == pytest.approx(40.0 * KMH / 0.3, rel=1e-12)


def test_run_stop_onset_speed_uses_the_given_rolling_radius_and_keeps_the_fmu_result():
    """Guards against the onset speed converted with the default radius (40 km/h on a 0.3 m
    wheel is 40 / 3.6 / 0.3 rad/s) or the FMU result dropped from the StopResult."""
    runner = StubRunner(_stop_signal)
    res = braking.run_stop(runner, 1.5e6, 40.0, 2.5, 0.3, 2e-4, p=PAPER)
    v0_rpm = 40.0 * KMH / 0.3 / RPM
    assert res.onset_time == pytest.approx(T0 + P, abs=3e-3)
    assert res.onset_rpm == pytest.approx(v0_rpm * (1.0 - res.onset_time / 2.5), rel=1e-9)
    assert res.onset_kmh == pytest.approx(40.0 * (1.0 - res.onset_time / 2.5), rel=1e-9)
    assert res.result is not None and res.result["time"][-1] == pytest.approx(2.5)
    assert len(res.result["time"]) == 12501


def test_run_stop_envelope_uses_the_given_window_and_span():
    """Guards against window= or span= not reaching the envelope: an 80 ms window and a 0.5 s
    span put the first centre at 0.04 + 0.25 s."""
    res = braking.run_stop(StubRunner(_stop_signal), p=PAPER, window=0.08, span=0.5)
    assert res.env_t[0] == pytest.approx(0.29, abs=1e-9)
    assert res.env_t[-1] == pytest.approx(3.0 - 0.29, abs=1e-9)
    assert res.onset_time == pytest.approx(T0 + P, abs=5e-3)  # sinusoid: same zero crossings


def test_run_stop_finds_the_onset_after_the_transient_and_its_speed():
    """Guards against an onset taken in the start-up transient (t < 0.3 s), a wrong speed at the
    onset, or a wrong envelope window/span/step."""
    res = braking.run_stop(StubRunner(_stop_signal), p=USER)
    assert res.onset_time == pytest.approx(T0 + P, abs=3e-3)
    v0_rpm = 50.0 * KMH / R_ROLL / RPM  # 417.1 rpm
    assert res.onset_rpm == pytest.approx(v0_rpm * (1.0 - res.onset_time / 3.0), rel=1e-9)
    assert res.onset_rpm == pytest.approx(v0_rpm * (1.0 - (T0 + P) / 3.0), abs=0.5)
    # the envelope centres: every 5 ms, from 0.02 s (half a 40 ms window) + 0.15 s (half the span)
    assert res.env_t[0] == pytest.approx(0.17, abs=1e-9)
    assert np.diff(res.env_t) == pytest.approx(np.full(len(res.env_t) - 1, 0.005), abs=1e-9)
    assert res.env_t[-1] == pytest.approx(3.0 - 0.17, abs=1e-9)
    # the smoothed growth follows G sin(...) times a positive factor: its sign at a quarter period
    k = int(np.argmin(abs(res.env_t - (T0 + P + P / 4))))
    assert res.env_growth[k] > 0.5 * G
    assert res.v0_kmh == 50.0 and res.duration == 3.0 and res.rolling_radius == R_ROLL
    assert res.pressure == 2.0e6


def test_run_stop_onset_honours_skip():
    """Guards against skip being ignored: past 1.1 s the next upward crossing is at 1.852 s."""
    res = braking.run_stop(StubRunner(_stop_signal), p=PAPER, skip=1.1)
    assert res.onset_time == pytest.approx(T0 + 2 * P, abs=3e-3)


def test_run_stop_without_growth_has_no_onset():
    """Guards against a made-up onset when the envelope only decays."""
    def decaying(start, kw):
        t = np.arange(0.0, kw["stop_time"] + 5e-5, kw["output_interval"])
        return {"time": t, "a_y1": np.exp(-2.0 * t) * np.sin(2 * math.pi * 200.0 * t)}

    res = braking.run_stop(StubRunner(decaying), p=PAPER)
    assert math.isnan(res.onset_time) and math.isnan(res.onset_rpm)
    assert res.env_growth == pytest.approx(np.full(len(res.env_growth), -2.0), abs=0.05)


def test_run_stop_clamp_force_and_eigenvalues_use_the_users_piston_area():
    """Guards against the stop's clamp force taken from the paper's A_piston while the FMU runs
    the user's (2 MPa x 4.5e-4 m2 = 900 N, not 720 N)."""
    res = braking.run_stop(StubRunner(_stop_signal), p=USER)
    assert res.clamp_force == pytest.approx(900.0, rel=1e-12)
    # critical speed of 900 N on this brake: two unstable eigenvalues just below, fewer above
    assert n_unstable(900.0, res.critical_rpm * 0.995, USER) >= 2
    assert n_unstable(900.0, res.critical_rpm * 1.005, USER) < 2
    assert n_unstable(720.0, res.critical_rpm * 0.995, USER) < 2  # 720 N: a lower critical speed
    # the linear growth along the stop at the speed of each envelope centre
    v0_rpm = 50.0 * KMH / R_ROLL / RPM
    assert len(res.linear_growth) == len(res.env_t)
    for k in (0, len(res.env_t) // 2, len(res.env_t) - 1):
        rpm = max(v0_rpm * (1.0 - res.env_t[k] / 3.0), 0.0)
        expected = linear.eigenvalues(900.0, rpm * RPM, USER).real.max()
        assert res.linear_growth[k] == pytest.approx(expected, rel=1e-9, abs=1e-9)


# --------------------------------------------------------------------------- drags

def _drag_runner(growth_of_rpm, stuck_of_rpm=lambda rpm: False, f=120.0):
    """Stub runner for drags: a_y1 = exp(g t) sin(2 pi f t), g from the start value disc_speed."""
    def make(start, kw):
        rpm = start["disc_speed"] / RPM
        dt = kw["output_interval"]
        t = np.arange(0.0, kw["stop_time"] + dt / 2, dt)
        g = growth_of_rpm(rpm)
        stuck = np.full(t.shape, 1.0 if stuck_of_rpm(rpm) else 0.0)
        return {"time": t, "a_y1": 3.0 * np.exp(g * t) * np.sin(2 * math.pi * f * t),
                "stuck1": stuck}
    return StubRunner(make)


def test_run_drag_runs_the_brake_at_its_point_and_reads_growth_frequency_and_rms():
    """Guards against a drag at another pressure/speed/brake, or a wrong growth, frequency or
    late RMS of a_y1 (for 3 sin(2 pi 120 t) the RMS is 3 / sqrt 2)."""
    runner = _drag_runner(lambda rpm: 0.0)
    pt, res = braking.run_drag(runner, 2.0e6, 150.0, p=USER, settings={"max_step": 5e-5})
    (start, kw), = runner.calls
    assert start["brake_pressure"] == 2.0e6 and start["disc_speed"] == pytest.approx(5 * math.pi)
    assert start["A_piston"] == 4.5e-4 and start["k2"] == 8.0e5 and start["max_step"] == 5e-5
    assert kw == {"stop_time": 1.5, "output_interval": 1e-4, "outputs": ["a_y1", "stuck1"]}
    assert res is not None and len(res["time"]) == 15001
    assert pt.rpm == 150.0 and isinstance(pt.rpm, float)
    assert pt.growth == pytest.approx(0.0, abs=0.02)
    assert pt.frequency == pytest.approx(120.0, abs=0.05)
    assert pt.rms_late == pytest.approx(3.0 / math.sqrt(2), rel=2e-3)
    assert pt.stick_fraction == 0.0


def test_run_drag_growth_is_the_envelope_rate_after_skip():
    """Guards against growth measured over the transient or with a wrong sign."""
    # growth -4 1/s before 0.5 s, +2 1/s after: with skip 0.5 only +2 is seen
    def make(start, kw):
        t = np.arange(0.0, 1.5 + 5e-5, 1e-4)
        s = np.where(t < 0.5, -4.0 * t, -2.0 + 2.0 * (t - 0.5))
        return {"time": t, "a_y1": np.exp(s) * np.sin(2 * math.pi * 100.0 * t),
                "stuck1": np.zeros(t.shape)}

    pt, _ = braking.run_drag(StubRunner(make), 1.0e6, 100.0, p=PAPER, skip=0.5)
    assert pt.growth == pytest.approx(2.0, abs=0.05)
    # skip 0.3: the least-squares slope of the log-envelope over the window centres in
    # [0.3 + 0.02, 1.5 - 0.02] (a second computation, on the exact log-envelope s(c))
    c = np.arange(0.32, 1.48 + 1e-9, 0.005)
    expected = np.polyfit(c, np.where(c < 0.5, -4.0 * c, -2.0 + 2.0 * (c - 0.5)), 1)[0]
    pt, _ = braking.run_drag(StubRunner(make), 1.0e6, 100.0, p=PAPER)
    assert pt.growth == pytest.approx(expected, abs=0.05)
    assert expected < 1.7


def test_run_drag_late_rms_and_stick_fraction_cover_the_last_0_2_s():
    """Guards against the late window not being the last 0.2 s (RMS with the mean removed;
    stuck from 1.4 s on is half of it)."""
    def make(start, kw):
        t = np.arange(0.0, 1.5 + 5e-5, 1e-4)
        a = np.where(t >= 1.3, 2.0, 0.0) * np.sin(2 * math.pi * 100.0 * t) + 7.0
        return {"time": t, "a_y1": a, "stuck1": (t > 1.4 + 5e-5).astype(float)}

    pt, _ = braking.run_drag(StubRunner(make), 1.0e6, 100.0, p=PAPER)
    assert pt.rms_late == pytest.approx(math.sqrt(2.0), rel=2e-3)  # offset 7 removed
    assert pt.stick_fraction == pytest.approx(0.5, abs=1e-3)


def test_run_drag_late_window_starts_0_2_s_before_the_last_sample():
    """Guards against the late window reaching back one sample further (10 ms output grid:
    the linings stuck up to 1.29 s only are not stuck in the last 0.2 s)."""
    def make(start, kw):
        t = np.round(np.arange(0.0, 1.5 + 5e-3, 0.01), 10)
        return {"time": t, "a_y1": np.sin(2 * math.pi * 10.0 * t),
                "stuck1": (t < 1.295).astype(float)}

    pt, _ = braking.run_drag(StubRunner(make), 1.0e6, 100.0, output_interval=0.01, p=PAPER)
    assert pt.stick_fraction == 0.0


def test_run_drag_late_window_includes_the_sample_0_2_s_before_the_last():
    """Guards against the late window losing its first sample: on a 10 ms grid ending at 1.5 s
    the last 0.2 s are the 21 samples 1.30 ... 1.50 (both ends), stuck only at 1.30: 1/21."""
    def make(start, kw):
        t = np.round(np.arange(0.0, 1.5 + 5e-3, 0.01), 10)
        return {"time": t, "a_y1": np.sin(2 * math.pi * 10.0 * t),
                "stuck1": (t < 1.305).astype(float)}

    assert 1.5 - 0.2 == 1.3  # the grid point 1.30 is exactly 0.2 s before the end
    pt, _ = braking.run_drag(StubRunner(make), 1.0e6, 100.0, output_interval=0.01, p=PAPER)
    assert pt.stick_fraction == pytest.approx(1.0 / 21.0, rel=1e-12)


def test_run_drag_growth_is_read_in_40_ms_windows_every_5_ms():
    """Guards against the envelope of a drag taken with other windows than the documented
    40 ms every 5 ms after skip (a slowly modulated signal: the windows change the slope)."""
    t = np.arange(0.0, 1.5 + 5e-5, 1e-4)
    a = np.exp(1.5 * t) * (1.0 + 0.9 * np.sin(2 * math.pi * 3.3 * t)) * np.sin(2 * math.pi * 150 * t)

    def make(start, kw):
        return {"time": t, "a_y1": a, "stuck1": np.zeros(t.shape)}

    from harness.analysis import metrics

    pt, _ = braking.run_drag(StubRunner(make), 1.0e6, 100.0, p=PAPER)
    # the definition, written out: RMS about the mean in [c - 20 ms, c + 20 ms), c from
    # 0.32 s every 5 ms; least-squares slope of log RMS
    c = np.arange(0.32, 1.48 + 1e-9, 0.005)
    env = []
    for ck in c:
        w = a[(t >= ck - 0.02 - 1e-12) & (t < ck + 0.02 - 1e-12)]
        env.append(math.sqrt(np.mean((w - w.mean()) ** 2)))
    expected = np.polyfit(c, np.log(env), 1)[0]
    assert pt.growth == pytest.approx(expected, rel=1e-3)
    # the other windows give another growth: the test can tell them apart
    for window, step in ((0.04, 0.04), (0.05, 0.005), (0.05, 0.05)):
        other = metrics.envelope_rate(t, a, t0=0.3, window=window, step=step)
        assert abs(other - expected) > 0.01  # 1/s (the growth is about 1.05 1/s)


def test_run_drag_reports_the_eigenvalues_of_its_point_with_the_users_piston():
    """Guards against the linear growth of a drag taken at another force or speed."""
    pt, _ = braking.run_drag(_drag_runner(lambda rpm: 0.0), 2.0e6, 100.0, p=USER)
    lam = linear.eigenvalues(900.0, 100.0 * RPM, USER)
    assert pt.linear_growth == pytest.approx(lam.real.max(), rel=1e-9)
    assert pt.n_unstable == int(np.sum(lam.real > 1e-6))
    assert pt.n_unstable >= 2


@pytest.mark.parametrize("duration, skip", [(0.5, 0.3), (0.45, 0.3), (0.7, 0.5)])
def test_run_drag_shorter_than_skip_plus_the_late_window_is_refused(duration, skip):
    """Guards against a drag with no samples after the transient and the 0.2 s late window."""
    with pytest.raises(UsageError) as exc:
        braking.run_drag(_drag_runner(lambda r: 0.0), 1e6, 100.0, duration, p=PAPER, skip=skip)
    assert str(exc.value) == (f"drag duration {duration!r} s must exceed skip + 0.2 s = "
                              f"{skip + 0.2} s")
    assert str(skip + 0.2) in ("0.5", "0.7")


def test_run_drag_just_longer_than_skip_plus_the_late_window_runs():
    """Guards against refusing a drag that is long enough."""
    runner = _drag_runner(lambda r: 0.0)
    braking.run_drag(runner, 1e6, 100.0, 0.51, p=PAPER)
    assert runner.calls[0][1]["stop_time"] == 0.51


@pytest.mark.parametrize("pressure", [-1.0, math.nan, math.inf])
def test_run_drag_refuses_a_negative_or_non_finite_pressure(pressure):
    """Guards against a drag at a meaningless pressure reaching the FMU."""
    runner = _drag_runner(lambda r: 0.0)
    with pytest.raises(UsageError, match="pressure must be finite and >= 0, got"):
        braking.run_drag(runner, pressure, 100.0, p=PAPER)
    assert runner.calls == []


def test_run_drag_at_zero_pressure_runs():
    """Guards against refusing the unloaded brake (pressure 0 is allowed)."""
    pt, _ = braking.run_drag(_drag_runner(lambda r: -1.0), 0.0, 100.0, p=PAPER)
    assert pt.n_unstable == 0


def test_drag_sweep_interpolates_the_onset_where_growth_changes_sign():
    """Guards against a wrong onset interpolation, unsorted speeds, or a stuck (limit-cycle)
    drag taken as a sign change: growth (100 - rpm) / 10 changes sign at 100 rpm."""
    stuck = {200.0}

    def g(rpm):
        return 0.5 if round(rpm) in stuck else (100.0 - rpm) / 10.0

    runner = _drag_runner(g, lambda rpm: round(rpm) in stuck)
    sw = braking.run_drag_sweep(runner, 2.0e6, rpms=[150, 50, 250, 200, 75], duration=1.0,
                                output_interval=2e-4, p=USER, settings={"max_step": 5e-5})
    assert [pt.rpm for pt in sw.points] == [50.0, 75.0, 150.0, 200.0, 250.0]
    assert len(sw.results) == 5 and sw.results[0]["time"][-1] == pytest.approx(1.0)
    assert all(kw == {"stop_time": 1.0, "output_interval": 2e-4, "outputs": ["a_y1", "stuck1"]}
               for _, kw in runner.calls)
    assert all(s["max_step"] == 5e-5 for s, _ in runner.calls)
    assert all(s["A_piston"] == 4.5e-4 and s["k2"] == 8e5 for s, _ in runner.calls)  # the user's
    assert sw.points[0].linear_growth == pytest.approx(
        linear.eigenvalues(900.0, 50.0 * RPM, USER).real.max(), rel=1e-9)
    assert [pt.stick_fraction for pt in sw.points] == [0.0, 0.0, 0.0, 1.0, 0.0]
    # 75 rpm: +2.5 1/s, 150 rpm: -5 1/s -> 75 + 2.5 * 75 / 7.5 = 100 rpm
    assert sw.onset_rpm == pytest.approx(100.0, abs=1.0)
    assert sw.clamp_force == pytest.approx(900.0, rel=1e-12)
    assert sw.pressure == 2.0e6 and sw.params is USER
    assert n_unstable(900.0, sw.critical_rpm * 0.995, USER) >= 2
    assert n_unstable(900.0, sw.critical_rpm * 1.005, USER) < 2


def test_drag_sweep_finds_a_sign_change_from_a_small_growth():
    """Guards against a threshold other than zero: +0.6 1/s at 50 rpm, -0.2 1/s at 100 rpm
    change sign at 50 + 0.6 * 50 / 0.8 = 87.5 rpm."""
    sw = braking.run_drag_sweep(_drag_runner(lambda r: {50: 0.6, 100: -0.2}[round(r)]), 1e6,
                                rpms=[50, 100], duration=0.6, p=PAPER)
    assert sw.onset_rpm == pytest.approx(87.5, abs=1.5)


def test_drag_sweep_takes_the_last_sign_change():
    """Guards against the onset of the first of two sign changes (the loop keeps the last)."""
    def g(rpm):
        return {25: 2.0, 50: -2.0, 100: 1.0, 150: -3.0}[round(rpm)]

    sw = braking.run_drag_sweep(_drag_runner(g), 1e6, rpms=[25, 50, 100, 150], duration=0.6,
                                p=PAPER)
    assert sw.onset_rpm == pytest.approx(100.0 + 1.0 * 50.0 / 4.0, abs=1.0)  # 112.5


def test_drag_sweep_without_a_sign_change_has_no_onset():
    """Guards against an onset made up from drags that all grow (or decay)."""
    sw = braking.run_drag_sweep(_drag_runner(lambda r: 1.0), 1e6, rpms=[50, 100], duration=0.6,
                                p=PAPER)
    assert math.isnan(sw.onset_rpm)
    sw = braking.run_drag_sweep(_drag_runner(lambda r: -1.0), 1e6, rpms=[50, 100], duration=0.6,
                                p=PAPER)
    assert math.isnan(sw.onset_rpm)


def test_drag_sweep_summary_names_the_limit_cycle_drags_it_left_out():
    """Guards against a summary that contradicts its table: a limit-cycle drag growing at
    50 rpm and a decaying one at 150 rpm were summed up as "does not change sign from growing
    to decaying between 50 and 150 rpm". The limit cycle is left out of the onset search, and
    the summary says so, and where the two drags put the onset."""
    sw = braking.run_drag_sweep(_drag_runner(lambda r: {50: 0.8, 150: -0.18}[round(r)],
                                             lambda r: round(r) == 50),
                                1e6, rpms=[50, 150], duration=0.6, p=PAPER)
    assert math.isnan(sw.onset_rpm)
    text = sw.summary()
    assert "between 50 and 150 rpm: no onset" not in text
    assert "1 drag without a limit cycle: no sign change" in text
    assert "left out of the onset search: the drag at 50 rpm, a stick-slip limit cycle" in text
    assert "the limit cycle at 50 rpm and the decay at 150 rpm put the onset between them" in text


def test_drag_sweep_summary_gives_the_range_of_the_drags_it_searched():
    """Guards against a range in the summary over drags the onset search did not read."""
    growth = {25: 0.5, 50: 0.4, 100: -1.0, 150: -2.0}
    sw = braking.run_drag_sweep(_drag_runner(lambda r: growth[round(r)],
                                             lambda r: round(r) in (25, 50)),
                                1e6, rpms=list(growth), duration=0.6, p=PAPER)
    assert [pt.rpm for pt in braking.onset_drags(sw.points)] == [100.0, 150.0]
    text = sw.summary()
    assert ("envelope growth of the drags without a limit cycle does not change sign from "
            "growing to decaying between 100 and 150 rpm") in text
    assert "left out of the onset search: the drags at 25, 50 rpm" in text
    assert "the limit cycle at 50 rpm and the decay at 100 rpm" in text
    # a sweep without limit cycles reads as before
    sw = braking.run_drag_sweep(_drag_runner(lambda r: -1.0), 1e6, rpms=[50, 100],
                                duration=0.6, p=PAPER)
    assert "left out" not in sw.summary() and "between 50 and 100 rpm: no onset" in sw.summary()


def test_drag_sweep_defaults_are_the_paper_pressure_and_speed_grid():
    """Guards against changed defaults: 2 MPa, drags at 25 ... 250 rpm of 1.5 s each."""
    runner = _drag_runner(lambda r: 0.0)
    sw = braking.run_drag_sweep(runner, p=PAPER)
    assert [pt.rpm for pt in sw.points] == [25.0, 50.0, 75.0, 100.0, 150.0, 200.0, 250.0]
    assert sw.pressure == 2.0e6
    assert all(s["brake_pressure"] == pytest.approx(2.0e6, rel=1e-12) for s, _ in runner.calls)
    assert all(kw == {"stop_time": 1.5, "output_interval": 1e-4, "outputs": ["a_y1", "stuck1"]}
               for _, kw in runner.calls)


def test_drag_sweep_without_speeds_is_refused():
    """Guards against an empty sweep passing silently."""
    with pytest.raises(UsageError, match="^give at least one drag speed$"):
        braking.run_drag_sweep(_drag_runner(lambda r: 0.0), 1e6, rpms=[], p=PAPER)


# =========================================================================== operating point

def test_split_overrides_sorts_physics_from_fmu_settings():
    """Guards against an FMU setting taken as physics (or the reverse) and physics not as float."""
    physics, settings = split_overrides({"k2": 8e5, "m1": 1, "max_step": 5e-5,
                                         "start_at_equilibrium": True})
    assert physics == {"k2": 8e5, "m1": 1.0} and type(physics["m1"]) is float
    assert settings == {"max_step": 5e-5, "start_at_equilibrium": True}
    assert settings["start_at_equilibrium"] is True  # a setting keeps its type
    assert split_overrides(None) == ({}, {})


def test_split_overrides_names_an_unknown_parameter_and_lists_the_known_ones():
    """Guards against a misspelt --set name ignored (or an unhelpful message)."""
    with pytest.raises(UsageError) as exc:
        split_overrides({"k2": 1.0, "kk2": 1.0})
    assert str(exc.value) == (
        "unknown parameter 'kk2': the FMU's parameters are m1, m2, mc, md, k1, k2, k3, k4, k5, "
        "k6, c1, c2, c3, c4, c5, c6, mu_c, delta_mu, omega_s, delta, R_E, A_piston, max_step, "
        "start_at_equilibrium")


def test_parameters_from_applies_physics_to_the_given_base():
    """Guards against the base ignored (the paper's brake used instead) or settings applied."""
    p = parameters_from({"k3": 7e5, "max_step": 5e-5}, USER)
    assert p.k3 == 7e5 and p.k2 == 8e5 and p.A_piston == 4.5e-4
    assert p.m1 == PAPER.m1
    assert parameters_from(None, USER) == USER


def test_parameters_from_turns_a_bad_value_into_a_usage_error():
    """Guards against a non-positive mass reaching the model (or a raw ValueError traceback)."""
    with pytest.raises(UsageError, match=r"parameter m1 must be > 0, got 0\.0"):
        parameters_from({"m1": 0.0}, PAPER)


def test_parameter_start_values_and_changes():
    """Guards against a start value missing (the FMU's own set would run) or a change not listed."""
    sv = parameter_start_values(USER)
    assert len(sv) == 22 and sv["A_piston"] == 4.5e-4 and sv["k2"] == 8e5 and sv["m1"] == 0.35
    assert all(type(v) is float for v in sv.values())
    assert parameter_changes(USER, PAPER) == {"A_piston": 4.5e-4, "k2": 8e5}
    assert parameter_changes(PAPER, PAPER) == {}


def test_operating_point_from_pressure_uses_the_piston_area_of_its_brake():
    """Guards against F from pressure with the paper's A_piston instead of the brake's own."""
    op = OperatingPoint.of(pressure=2.0e6, rpm=150.0, parameters=USER)
    assert op.F == pytest.approx(900.0, rel=1e-12) and type(op.F) is float
    op = OperatingPoint.of(pressure_mpa=2.0, rpm=150.0, overrides={"A_piston": 5e-4})
    assert op.F == pytest.approx(1000.0, rel=1e-12)
    assert op.pressure == pytest.approx(2.0e6, rel=1e-12)
    assert op.pressure_mpa == pytest.approx(2.0, rel=1e-12)
    op = OperatingPoint.of(F=720, rpm=150.0)
    assert op.F == 720.0 and type(op.F) is float
    assert op.pressure == pytest.approx(2.0e6, rel=1e-12)  # paper's A = 3.6e-4 m2


def test_operating_point_speed_from_rpm_kmh_or_omega():
    """Guards against a wrong rpm or km/h conversion, or a lost direction of rotation."""
    op = OperatingPoint.of(F=500.0, rpm=300.0)
    assert op.Omega == pytest.approx(10 * math.pi, rel=1e-12) and op.rpm == pytest.approx(300.0)
    op = OperatingPoint.of(F=500.0, speed_kmh=36.0, rolling_radius=0.25)
    assert op.Omega == pytest.approx(40.0, rel=1e-12)
    assert op.speed_kmh(0.25) == pytest.approx(36.0, rel=1e-12)
    assert op.speed_kmh() == pytest.approx(40.0 * R_ROLL * 3.6, rel=1e-12)
    op = OperatingPoint.of(F=500.0, speed_kmh=36.0)
    assert op.Omega == pytest.approx(10.0 / R_ROLL, rel=1e-12)
    op = OperatingPoint.of(F=500.0, Omega=-12)
    assert op.Omega == -12.0 and type(op.Omega) is float


@pytest.mark.parametrize("kwargs, got", [
    (dict(rpm=1.0), "none"), (dict(F=1.0, pressure=1.0, rpm=1.0), "F, pressure"),
    (dict(pressure=1.0, pressure_mpa=1.0, rpm=1.0), "pressure, pressure_mpa"),
])
def test_operating_point_needs_exactly_one_force(kwargs, got):
    """Guards against two conflicting loads silently resolved."""
    with pytest.raises(UsageError, match=rf"give exactly one of clamp force F \[N\], pressure "
                                         rf"\[Pa\] or pressure_mpa \[MPa\] \(got {got}\)"):
        OperatingPoint.of(**kwargs)


@pytest.mark.parametrize("kwargs, got", [
    (dict(F=1.0), "none"), (dict(F=1.0, rpm=1.0, Omega=1.0), "rpm, Omega"),
    (dict(F=1.0, Omega=1.0, speed_kmh=1.0), "Omega, speed_kmh"),
])
def test_operating_point_needs_exactly_one_speed(kwargs, got):
    """Guards against two conflicting speeds silently resolved."""
    with pytest.raises(UsageError, match=rf"give exactly one of rpm, Omega \[rad/s\] or speed_kmh "
                                         rf"\[km/h\] \(got {got}\)"):
        OperatingPoint.of(**kwargs)


@pytest.mark.parametrize("label, kwargs", [
    ("F", dict(F=math.nan, rpm=1.0)), ("pressure", dict(pressure=math.inf, rpm=1.0)),
    ("pressure_mpa", dict(pressure_mpa="2", rpm=1.0)), ("rpm", dict(F=1.0, rpm=math.nan)),
    ("Omega", dict(F=1.0, Omega=-math.inf)), ("speed_kmh", dict(F=1.0, speed_kmh="3")),
])
def test_operating_point_refuses_non_finite_or_non_numeric_inputs(label, kwargs):
    """Guards against nan/inf/strings turning into a meaningless operating point."""
    with pytest.raises(UsageError, match=rf"^{label} must be a finite number, got "):
        OperatingPoint.of(**kwargs)


def test_operating_point_refuses_a_negative_clamp_force_naming_its_pressure():
    """Guards against a negative clamp force (it would pull the linings off the disc)."""
    with pytest.raises(UsageError, match=r"clamp force must be >= 0 N, got -360\.0 N \(-1 MPa\)"):
        OperatingPoint.of(F=-360.0, rpm=10.0)
    with pytest.raises(UsageError, match=r"\(-2 MPa\)"):
        OperatingPoint.of(pressure_mpa=-2.0, rpm=10.0)
    assert OperatingPoint.of(F=0.0, rpm=10.0).F == 0.0  # zero is the unloaded brake


@pytest.mark.parametrize("F, Omega, name", [(math.inf, 1.0, "F"), ("1", 1.0, "F"),
                                            (1.0, math.nan, "Omega"), (1.0, None, "Omega")])
def test_operating_point_built_directly_refuses_non_finite_values(F, Omega, name):
    """Guards against the dataclass accepting what OperatingPoint.of refuses."""
    with pytest.raises(UsageError, match=rf"operating point: {name} must be a finite number"):
        OperatingPoint(F, Omega, PAPER)


def test_operating_point_base_is_the_given_brake_or_the_papers():
    """Guards against the parameters= base ignored, or overrides not applied on top of it."""
    op = OperatingPoint.of(F=500.0, rpm=100.0, parameters=USER, overrides={"k3": 7e5})
    assert op.parameters == USER.with_values(k3=7e5)
    assert OperatingPoint.of(F=500.0, rpm=100.0).parameters == PAPER


def test_parameter_set_is_read_under_the_overrides_and_over_the_base(tmp_path):
    """Guards against a .ssv winning over an explicit --set, or the base winning over the .ssv."""
    ssv = write_ssv({"k2": 9e5, "k3": 7e5, "max_step": 5e-5}, tmp_path / "b.ssv")
    op = OperatingPoint.of(F=500.0, rpm=100.0, parameter_set=str(ssv), parameters=USER,
                           overrides={"k2": 6e5})
    assert op.parameters.k2 == 6e5          # --set wins over the .ssv
    assert op.parameters.k3 == 7e5          # the .ssv wins over the base
    assert op.parameters.A_piston == 4.5e-4  # the base fills the rest
    assert op.settings == {"max_step": 5e-5}
    op = OperatingPoint.of(F=500.0, rpm=100.0, parameter_set=str(ssv))
    assert op.parameters.k2 == 9e5


def test_label_names_force_pressure_and_speed():
    """Guards against a label with the wrong pressure or units."""
    op = OperatingPoint.of(F=1000.0, rpm=150.0)
    assert op.label() == "1000 N (2.78 MPa), 150 rpm"  # 1000 / 3.6e-4 Pa = 2.78 MPa


def test_start_values_carry_inputs_every_parameter_and_settings():
    """Guards against the FMU started at another pressure/speed or brake than the analysis."""
    op = OperatingPoint.of(F=900.0, rpm=150.0, parameters=USER, overrides={"max_step": 5e-5})
    sv = op.start_values()
    assert sv["brake_pressure"] == pytest.approx(2.0e6, rel=1e-12)  # 900 N / 4.5e-4 m2
    assert sv["disc_speed"] == pytest.approx(5 * math.pi, rel=1e-12)
    assert sv["max_step"] == 5e-5 and "start_at_equilibrium" not in sv
    assert {k: sv[k] for k in USER.as_dict()} == USER.as_dict()
    assert len(sv) == 22 + 3


def test_start_values_from_equilibrium_wins_over_the_setting():
    """Guards against the explicit from_equilibrium argument dropped or not a bool."""
    op = OperatingPoint.of(F=900.0, rpm=150.0, overrides={"start_at_equilibrium": True})
    assert op.start_values()["start_at_equilibrium"] is True
    assert op.start_values(False)["start_at_equilibrium"] is False
    assert op.start_values(from_equilibrium=1)["start_at_equilibrium"] is True


def test_spectrum_and_equilibrium_are_those_of_the_point():
    """Guards against the eigen-analysis or equilibrium taken at another force, speed or brake."""
    op = OperatingPoint.of(pressure=2.0e6, rpm=100.0, parameters=USER)
    spec = op.spectrum()
    lam = linear.eigenvalues(900.0, 100.0 * RPM, USER)
    assert spec.F == pytest.approx(900.0) and spec.rpm == pytest.approx(100.0)
    assert spec.growth_rate == pytest.approx(lam.real.max(), rel=1e-9)
    eq = op.equilibrium()
    mu = USER.mu_c + USER.delta_mu * math.exp(-(100.0 * RPM / USER.omega_s) ** USER.delta)
    assert eq[2] == pytest.approx(2 * 900.0 * mu / USER.k6, rel=1e-9)   # yc = 2 Ff0 / k6
    assert eq[3] == pytest.approx(-900.0 / (USER.k1 + USER.k3), rel=1e-9)  # x1 = -F/(k1+k3)


def test_with_overrides_applies_to_this_brake_and_merges_settings():
    """Guards against overrides applied to the paper's brake or settings replaced, not merged."""
    op = OperatingPoint.of(F=900.0, rpm=150.0, parameters=USER, overrides={"max_step": 5e-5})
    op2 = op.with_overrides({"k3": 7e5, "start_at_equilibrium": True})
    assert op2.F == 900.0 and op2.Omega == op.Omega
    assert op2.parameters == USER.with_values(k3=7e5)
    assert op2.settings == {"max_step": 5e-5, "start_at_equilibrium": True}
    assert op.settings == {"max_step": 5e-5}
    with pytest.raises(UsageError):
        op.with_overrides({"nope": 1.0})


# =========================================================================== SSP

D = f"{{{ssp.SSD_NS}}}"
C = f"{{{ssp.SSC_NS}}}"
O = f"{{{ssp.OMS_NS}}}"


def _connectors(el):
    return [(c.get("name"), c.get("kind")) for c in el.findall(f"{D}Connectors/{D}Connector")]


def test_ssd_is_pretty_utf8_xml_with_the_ssp_prefixes():
    """Guards against an SSD without its XML declaration or with ns0-style prefixes."""
    text = ssp.ssd_xml()
    assert text.startswith(b'<?xml version="1.0" encoding="UTF-8"?>\n<ssd:SystemStructureDescription')
    assert b"\n  <ssd:System " in text and b"<ssc:Real/>" in text and b"<oms:Annotations>" in text


def test_ssd_root_system_and_experiment():
    """Guards against a wrong system name, version, step or stop time in the SSD."""
    root = ET.fromstring(ssp.ssd_xml(stop_time=2.5, step=2e-4))
    assert root.tag == D + "SystemStructureDescription"
    assert root.get("version") == "1.0" and root.get("name") == "BrakingQuarterVehicle"
    assert root.get("generationTool") == "DiscBrake7DOF harness.simulation.ssp"
    assert root.get("description") == ("Quarter vehicle braked by the 7-DOF disc-brake FMU "
                                       "(fixed step 0.0002 s; the exchange order is the host's)")
    system, = root.findall(D + "System")
    assert system.get("name") == "BrakingQuarterVehicle"
    exp, = root.findall(D + "DefaultExperiment")
    assert exp.get("startTime") == "0.0" and exp.get("stopTime") == "2.5"
    info, = exp.findall(f"{D}Annotations/{C}Annotation/{O}Annotations/{O}SimulationInformation")
    assert exp.find(f"{D}Annotations/{C}Annotation").get("type") == "org.openmodelica"
    assert info.attrib == {"resultFile": "BrakingQuarterVehicle_res.csv", "loggingInterval": "0.0",
                           "bufferSize": "10", "signalFilter": ".*"}
    assert list(info) == []
    master, = system.findall(f"{D}Annotations/{C}Annotation/{O}Annotations/"
                             f"{O}SimulationInformation/{O}FixedStepMaster")
    assert master.attrib == {"description": "oms-ma", "stepSize": "0.0002",
                             "absoluteTolerance": "0.0001", "relativeTolerance": "0.0001"}
    assert system.find(f"{D}Annotations/{C}Annotation").get("type") == "org.openmodelica"
    sysinfo = system.find(f"{D}Annotations/{C}Annotation/{O}Annotations/{O}SimulationInformation")
    assert sysinfo.attrib == {}


def test_ssd_defaults_are_3_5_s_at_0_1_ms():
    """Guards against changed default stop time or step."""
    root = ET.fromstring(ssp.ssd_xml())
    assert root.find(D + "DefaultExperiment").get("stopTime") == "3.5"
    assert root.find(f".//{O}FixedStepMaster").get("stepSize") == "0.0001"
    assert root.find(f"{D}System/{D}Connectors") is not None  # boundary by default
    assert root.find(f".//{D}ParameterBindings") is None      # no binding by default


def test_ssd_components_connectors_and_connections():
    """Guards against a missing or misdirected connector or connection of the closed loop."""
    root = ET.fromstring(ssp.ssd_xml())
    system = root.find(D + "System")
    assert _connectors(system) == [(v, "output") for v in (
        "vehicle_speed", "disc_speed", "distance", "brake_torque", "a_y1", "y1", "v_y1")]
    assert all(c.find(C + "Real") is not None
               for c in system.findall(f"{D}Connectors/{D}Connector"))
    comps = {c.get("name"): c for c in system.findall(f"{D}Elements/{D}Component")}
    assert list(comps) == ["vehicle", "brake"]
    assert comps["vehicle"].get("source") == "resources/QuarterVehicle.fmu"
    assert comps["brake"].get("source") == "resources/DiscBrake7DOF.fmu"
    assert {c.get("type") for c in comps.values()} == {"application/x-fmu-sharedlibrary"}
    # inputs first, then outputs, each sorted by name
    assert _connectors(comps["vehicle"]) == [
        ("brake_torque", "input"), ("brake_pressure", "output"), ("disc_speed", "output"),
        ("distance", "output"), ("vehicle_speed", "output")]
    assert _connectors(comps["brake"]) == [
        ("brake_pressure", "input"), ("disc_speed", "input"), ("a_y1", "output"),
        ("brake_torque", "output"), ("v_y1", "output"), ("y1", "output")]
    assert all(c.find(C + "Real") is not None for c in comps["brake"].iter(D + "Connector"))
    conns = [(c.get("startElement"), c.get("startConnector"), c.get("endElement"),
              c.get("endConnector")) for c in system.findall(f"{D}Connections/{D}Connection")]
    assert conns == [
        ("vehicle", "disc_speed", "brake", "disc_speed"),
        ("vehicle", "brake_pressure", "brake", "brake_pressure"),
        ("brake", "brake_torque", "vehicle", "brake_torque"),
        ("vehicle", "vehicle_speed", None, "vehicle_speed"), ("vehicle", "disc_speed", None, "disc_speed"),
        ("vehicle", "distance", None, "distance"), ("brake", "brake_torque", None, "brake_torque"),
        ("brake", "a_y1", None, "a_y1"), ("brake", "y1", None, "y1"), ("brake", "v_y1", None, "v_y1")]


def test_ssd_without_boundary_has_no_system_connectors():
    """Guards against the libcosim variant keeping connections without an endElement."""
    system = ET.fromstring(ssp.ssd_xml(boundary=False)).find(D + "System")
    assert system.find(D + "Connectors") is None
    conns = system.findall(f"{D}Connections/{D}Connection")
    assert len(conns) == 3 and all(c.get("endElement") for c in conns)
    brake = system.find(f"{D}Elements/{D}Component[@name='brake']")
    assert _connectors(brake) == [("brake_pressure", "input"), ("disc_speed", "input"),
                                  ("brake_torque", "output")]


def test_ssd_binds_the_parameter_set_to_the_brake_only():
    """Guards against the brake parameter set bound to the vehicle or not at all."""
    system = ET.fromstring(ssp.ssd_xml(brake_parameters=True)).find(D + "System")
    binding, = system.findall(f".//{D}ParameterBindings/{D}ParameterBinding")
    assert binding.attrib == {"source": "resources/DiscBrake7DOF.ssv",
                              "type": "application/x-ssp-parameter-set"}
    brake = system.find(f"{D}Elements/{D}Component[@name='brake']")
    assert brake.find(f"{D}ParameterBindings/{D}ParameterBinding") is binding


# --------------------------------------------------------------------------- archives

BRAKE_VARS = [("brake_pressure", "input"), ("disc_speed", "input"), ("brake_torque", "output"),
              ("a_y1", "output"), ("y1", "output"), ("v_y1", "output")]
VEHICLE_VARS = [("brake_torque", "input"), ("disc_speed", "output"), ("brake_pressure", "output"),
                ("vehicle_speed", "output"), ("distance", "output")]


START = '<Real start="0.0"/>'


def _model_description(name, variables):
    svs = "".join(
        f'<ScalarVariable name="{v}" valueReference="{i}" causality="{c}" '
        f'variability="continuous">{START if c == "input" else "<Real/>"}'
        "</ScalarVariable>" for i, (v, c) in enumerate(variables, 1))
    outs = "".join(f'<Unknown index="{i}"/>' for i, (_, c) in enumerate(variables, 1)
                   if c == "output")
    return ('<?xml version="1.0" encoding="UTF-8"?><fmiModelDescription fmiVersion="2.0" '
            f'modelName="{name}" guid="{{00000000-0000-0000-0000-000000000000}}">'
            f'<CoSimulation modelIdentifier="{name}"/><ModelVariables>{svs}</ModelVariables>'
            f"<ModelStructure><Outputs>{outs}</Outputs></ModelStructure></fmiModelDescription>")


def _tiny_fmu(path, name, variables):
    """A zip with only a modelDescription.xml: enough for write_ssp and validate_ssp."""
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("modelDescription.xml", _model_description(name, variables))
    return path


def _fmus(tmp_path, brake_vars=BRAKE_VARS, vehicle_vars=VEHICLE_VARS):
    return (_tiny_fmu(tmp_path / "b.fmu", "DiscBrake7DOF", brake_vars),
            _tiny_fmu(tmp_path / "v.fmu", "QuarterVehicle", vehicle_vars))


def _rezip(src, dst, ssd=None, drop=()):
    """Copy an SSP archive, with another SystemStructure.ssd and/or members left out."""
    with zipfile.ZipFile(src) as a, zipfile.ZipFile(dst, "w") as b:
        for n in a.namelist():
            if n in drop:
                continue
            b.writestr(n, ssd if (ssd is not None and n == "SystemStructure.ssd") else a.read(n))
    return dst


@pytest.fixture(scope="module")
def schema_tools():
    """Import the schema validators and build the XSD 1.1 schema once: their first use compiles
    the meta-schema and its regular expressions (about 0.5 s, cached for later schemas)."""
    import fmpy.ssp
    import lxml.etree
    import pyssp_standard
    import xmlschema

    xmlschema.XMLSchema11(str(Path(pyssp_standard.__file__).parent / "resources"
                              / "SystemStructureDescription11.xsd"))
    lxml.etree.XMLSchema(lxml.etree.parse(str(Path(fmpy.ssp.__file__).parent / "schema"
                                              / "SystemStructureDescription.xsd")))


def test_write_ssp_packs_the_ssd_and_both_fmus(tmp_path):
    """Guards against an FMU stored under the other's name or a missing SSD."""
    b, v = _fmus(tmp_path)
    out = ssp.write_ssp(b, v, tmp_path / "sub" / "dir" / "loop.ssp", stop_time=2.0, step=5e-4)
    assert out == tmp_path / "sub" / "dir" / "loop.ssp" and out.is_file()
    with zipfile.ZipFile(out) as z:
        assert sorted(z.namelist()) == ["SystemStructure.ssd", "resources/DiscBrake7DOF.fmu",
                                        "resources/QuarterVehicle.fmu"]
        assert z.read("resources/DiscBrake7DOF.fmu") == b.read_bytes()
        assert z.read("resources/QuarterVehicle.fmu") == v.read_bytes()
        assert z.getinfo("SystemStructure.ssd").compress_type == zipfile.ZIP_DEFLATED
        root = ET.fromstring(z.read("SystemStructure.ssd"))
    assert root.find(D + "DefaultExperiment").get("stopTime") == "2.0"
    assert root.find(f".//{O}FixedStepMaster").get("stepSize") == "0.0005"
    assert root.find(f"{D}System/{D}Connectors") is not None
    assert root.find(f".//{D}ParameterBindings") is None
    assert ssp.bound_brake_parameters(out) == {}


def test_write_ssp_without_boundary_writes_the_libcosim_variant(tmp_path):
    """Guards against boundary=False not reaching the SSD."""
    out = ssp.write_ssp(*_fmus(tmp_path), tmp_path / "x.ssp", boundary=False)
    with zipfile.ZipFile(out) as z:
        root = ET.fromstring(z.read("SystemStructure.ssd"))
    assert root.find(f"{D}System/{D}Connectors") is None
    assert root.find(D + "DefaultExperiment").get("stopTime") == "3.5"
    assert root.find(f".//{O}FixedStepMaster").get("stepSize") == "0.0001"


def test_write_ssp_carries_and_binds_the_brake_parameter_set(tmp_path):
    """Guards against a parameter set that is not in the archive, not bound, or changed."""
    ssv = write_ssv({"k2": 9e5, "mu_c": 0.3, "max_step": 5e-5}, tmp_path / "mine.ssv")
    out = ssp.write_ssp(*_fmus(tmp_path), tmp_path / "x.ssp", parameter_set=ssv)
    with zipfile.ZipFile(out) as z:
        assert ssp.BRAKE_SSV in z.namelist()
        root = ET.fromstring(z.read("SystemStructure.ssd"))
        carried = ET.fromstring(z.read(ssp.BRAKE_SSV))
    binding = root.find(f"{D}System/{D}Elements/{D}Component[@name='brake']/"
                        f"{D}ParameterBindings/{D}ParameterBinding")
    assert binding.get("source") == "resources/DiscBrake7DOF.ssv"
    assert carried.get("name") == "brake" and carried.get("description") == "from mine.ssv"
    assert ssp.bound_brake_parameters(out) == {"k2": 9e5, "mu_c": 0.3, "max_step": 5e-5}


def test_a_broken_parameter_set_in_an_ssp_is_named_as_the_file_inside_the_archive(tmp_path):
    """The refusal names x.ssp:resources/DiscBrake7DOF.ssv, not the temporary copy it was read
    from (a path that no longer exists when the user reads the message)."""
    good = tmp_path / "good.ssp"
    ssv = write_ssv({"k2": 9e5}, tmp_path / "mine.ssv")
    ssp.write_ssp(*_fmus(tmp_path), good, parameter_set=ssv)
    bad = tmp_path / "bad.ssp"
    with zipfile.ZipFile(good) as src, zipfile.ZipFile(bad, "w") as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == ssp.BRAKE_SSV:
                data = data.replace(b'name="k2"', b'name="k9"')
            dst.writestr(info, data)
    with pytest.raises(UsageError) as exc:
        ssp.bound_brake_parameters(bad)
    msg = str(exc.value)
    assert msg.startswith(f"{bad}:{ssp.BRAKE_SSV}: ") and "k9" in msg and "ssp_ssv_" not in msg


def test_write_ssp_refuses_a_wrong_suffix_and_missing_fmus(tmp_path):
    """Guards against an archive hosts do not recognise, or one without an FMU."""
    b, v = _fmus(tmp_path)
    with pytest.raises(UsageError, match="SSP file name must end in .ssp, got .*x.zip"):
        ssp.write_ssp(b, v, tmp_path / "x.zip")
    with pytest.raises(FileNotFoundError, match="no brake FMU at .*nope.fmu"):
        ssp.write_ssp(tmp_path / "nope.fmu", v, tmp_path / "x.ssp")
    with pytest.raises(FileNotFoundError, match="no vehicle FMU at .*nope.fmu"):
        ssp.write_ssp(b, tmp_path / "nope.fmu", tmp_path / "x.ssp")
    assert not (tmp_path / "x.ssp").exists()


def test_write_ssp_refuses_a_bad_parameter_set(tmp_path):
    """Guards against a broken .ssv packed unchecked."""
    bad = tmp_path / "bad.ssv"
    bad.write_text("<not-a-parameter-set/>")
    with pytest.raises(UsageError, match="not an SSP 1.0 ParameterSet"):
        ssp.write_ssp(*_fmus(tmp_path), tmp_path / "x.ssp", parameter_set=bad)


def test_validate_ssp_accepts_the_written_archive(tmp_path, schema_tools):
    """Guards against the checks refusing a correct closed loop (both variants)."""
    b, v = _fmus(tmp_path)
    assert ssp.validate_ssp(ssp.write_ssp(b, v, tmp_path / "a.ssp")) == []
    assert ssp.validate_ssp(ssp.write_ssp(b, v, tmp_path / "b.ssp", boundary=False)) == []


def test_validate_ssp_without_an_ssd(tmp_path, schema_tools):
    """Guards against an archive without its system description passing."""
    src = ssp.write_ssp(*_fmus(tmp_path), tmp_path / "a.ssp")
    bad = _rezip(src, tmp_path / "bad.ssp", drop=("SystemStructure.ssd",))
    assert ssp.validate_ssp(bad) == [f"{bad}: no SystemStructure.ssd"]


def test_validate_ssp_names_a_connector_that_is_not_a_variable_or_has_another_causality(
        tmp_path, schema_tools):
    """Guards against connectors checked against nothing (or not at all)."""
    brake_vars = [(n, "input" if n == "a_y1" else c) for n, c in BRAKE_VARS if n != "y1"]
    src = ssp.write_ssp(*_fmus(tmp_path, brake_vars=brake_vars), tmp_path / "a.ssp")
    assert ssp.validate_ssp(src) == [
        "component brake: connector a_y1 is output but the FMU variable is input",
        "component brake: connector y1 is not a variable of resources/DiscBrake7DOF.fmu"]


def test_validate_ssp_names_a_component_missing_from_the_archive(tmp_path, schema_tools):
    """Guards against a component whose FMU is absent, and its connections, passing."""
    src = ssp.write_ssp(*_fmus(tmp_path), tmp_path / "a.ssp", boundary=False)
    bad = _rezip(src, tmp_path / "bad.ssp", drop=("resources/QuarterVehicle.fmu",))
    assert ssp.validate_ssp(bad) == [
        "component vehicle: source resources/QuarterVehicle.fmu is not in the archive",
        "connection vehicle.disc_speed -> brake.disc_speed: joins None to input",
        "connection vehicle.brake_pressure -> brake.brake_pressure: joins None to input",
        "connection brake.brake_torque -> vehicle.brake_torque: joins output to None"]


def _edited_ssd(src, edit):
    with zipfile.ZipFile(src) as z:
        root = ET.fromstring(z.read("SystemStructure.ssd"))
    edit(root)
    return ET.tostring(root, xml_declaration=True, encoding="UTF-8")


def test_validate_ssp_names_connections_that_run_against_the_connectors(tmp_path, schema_tools):
    """Guards against an input driving an output, or a system input/output used backwards."""
    src = ssp.write_ssp(*_fmus(tmp_path), tmp_path / "a.ssp")

    def edit(root):
        system = root.find(D + "System")
        first = system.find(f"{D}Connections/{D}Connection")  # vehicle.disc_speed -> brake.disc_speed
        first.set("startElement", "brake")
        first.set("endElement", "vehicle")
        # a system input feeding the brake, and a system "input" fed by the brake
        conns = system.find(D + "Connectors")
        ET.SubElement(ET.SubElement(conns, D + "Connector", name="p_in", kind="input"), C + "Real")
        system.find(f"{D}Connectors/{D}Connector[@name='y1']").set("kind", "input")
        ET.SubElement(system.find(D + "Connections"), D + "Connection", startConnector="p_in",
                      endElement="brake", endConnector="brake_pressure")

    bad = _rezip(src, tmp_path / "bad.ssp", ssd=_edited_ssd(src, edit))
    assert ssp.validate_ssp(bad) == [
        "connection brake.disc_speed -> vehicle.disc_speed: joins input to output",
        "connection brake.y1 -> None.y1: joins output to input"]


def test_validate_ssp_reports_both_schemas(tmp_path, schema_tools):
    """Guards against a schema-invalid SSD passing either schema check."""
    src = ssp.write_ssp(*_fmus(tmp_path), tmp_path / "a.ssp")

    def edit(root):
        root.find(D + "System").set("bogus", "1")

    bad = _rezip(src, tmp_path / "bad.ssp", ssd=_edited_ssd(src, edit))
    problems = ssp.validate_ssp(bad)
    # the first line of xmlschema's message names the element and the refused attribute
    assert problems[0].startswith("pyssp-standard SSD schema: failed validating {")
    assert "'bogus': '1'" in problems[0] and "\n" not in problems[0]
    assert problems[1].startswith("FMPy SSD schema: line ")
    assert problems[1].endswith("The attribute 'bogus' is not allowed.")
    assert len(problems) == 2


@pytest.mark.parametrize("module", ["xmlschema", "lxml.etree", "pyssp_standard"])
def test_validate_ssp_without_a_schema_package_names_the_extra(tmp_path, monkeypatch, module):
    """Guards against a bare ImportError (or a wrong pip hint) when the 'system' extra is missing."""
    src = ssp.write_ssp(*_fmus(tmp_path), tmp_path / "a.ssp")
    monkeypatch.setitem(sys.modules, module, None)  # import of it now raises ImportError
    with pytest.raises(UsageError) as exc:
        ssp.validate_ssp(src)
    assert str(exc.value) == (f"SSP schema validation needs the 'system' extra ({module} is not "
                              "installed): pip install 'discbrake7dof[system]'")


def test_validate_ssp_without_a_system(tmp_path, schema_tools):
    """Guards against an SSD without ssd:System passing the reference checks."""
    src = ssp.write_ssp(*_fmus(tmp_path), tmp_path / "a.ssp")

    def edit(root):
        root.remove(root.find(D + "System"))

    bad = _rezip(src, tmp_path / "bad.ssp", ssd=_edited_ssd(src, edit))
    problems = ssp.validate_ssp(bad)
    assert problems[-1] == "no ssd:System"
    assert any(p.startswith("FMPy SSD schema") for p in problems)


def test_simulate_with_fmpy_applies_the_bound_parameters(tmp_path, monkeypatch):
    """Guards against fmpy running the default brake of an SSP that binds another one."""
    import fmpy.ssp.simulation

    calls = []
    monkeypatch.setattr(fmpy.ssp.simulation, "simulate_ssp",
                        lambda path, **kw: calls.append((path, kw)) or "result")
    ssv = write_ssv({"k2": 9e5, "mu_c": 0.3}, tmp_path / "mine.ssv")
    b, v = _fmus(tmp_path)
    bound = ssp.write_ssp(b, v, tmp_path / "bound.ssp", parameter_set=ssv)
    plain = ssp.write_ssp(b, v, tmp_path / "plain.ssp")
    assert ssp.simulate_with_fmpy(bound, stop_time=1.5, step=2e-4) == "result"
    assert ssp.simulate_with_fmpy(plain, 1.0, 1e-4) == "result"
    (p1, kw1), (p2, kw2) = calls
    assert p1 == str(bound) and isinstance(p1, str)
    assert {k: kw1[k] for k in ("start_time", "stop_time", "step_size")} == \
        {"start_time": 0.0, "stop_time": 1.5, "step_size": 2e-4}
    assert [(q.name, q.value) for q in kw1["parameter_set"].parameters] == \
        [("brake.k2", 9e5), ("brake.mu_c", 0.3)]
    assert kw2["parameter_set"] is None and kw2["stop_time"] == 1.0 and kw2["step_size"] == 1e-4
