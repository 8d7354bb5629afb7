"""A saturated self-excited oscillation without sticking is a limit cycle (verdict.py).

A friction law with delta > 1 (the Stribeck exponent) has no slope at zero slip: a brake
with it can be unstable at its equilibrium and still never stick, its growth saturated in
pure slip. The time-domain verdict used to know a limit cycle only by a lining sticking
late in the run, and called that oscillation "marginal": a false disagreement (exit 1)
with a correct eigenvalue verdict. These tests hold the run's own evidence for it (a
steady envelope that carries the odd harmonic of a nonlinear friction force), and that a
neutral linear oscillation, a died-out one and the paper's marginal cell are not read so.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from discbrake7dof.physics import DEFAULT

from harness.analysis import linear, metrics
from harness.analysis import verdict as V
from harness.analysis.time_domain import run_verdict
from harness.simulation.fmu import FMURunner

#: the brake of the report: delta = 1.6, stiffer, heavier disc (harness.physics names, SI)
PURE_SLIP = dataclasses.replace(DEFAULT, mu_c=0.38, delta_mu=0.1, omega_s=12.0, delta=1.6,
                                k4=1.6e6, md=9.0, c6=80.0)

F_N, RPM_ = 800.0, 25.0
f0 = 77.4  # the in-phase y-mode [Hz]


def _t(stop=3.0, dt=1e-3):
    return np.arange(0.0, stop + dt / 2, dt)


def test_harmonic_ratio_reads_a_third_harmonic_and_not_a_pure_sine():
    t = _t()
    pure = np.sin(2 * np.pi * f0 * t)
    assert metrics.harmonic_ratio(t, pure) < 1e-5  # the Hann window's leakage only
    for h in (3e-3, 1e-2, 0.1):
        x = pure + h * np.sin(2 * np.pi * 3 * f0 * t + 0.4)
        assert metrics.harmonic_ratio(t, x) == pytest.approx(h, rel=0.05)
    # 3 f above the Nyquist frequency of 2 ms sampling: not measured (nan), not 0
    t2 = _t(dt=2e-3)
    assert np.isnan(metrics.harmonic_ratio(t2, np.sin(2 * np.pi * 120.0 * t2)))
    assert np.isnan(metrics.harmonic_ratio(t, np.zeros_like(t)))


def _start(t, x):
    """x after a from-rest start: a step transient twice its size in the first 50 ms."""
    return x * (1.0 + np.exp(-t / 0.02))


def test_a_steady_nonlinear_oscillation_without_sticking_is_a_limit_cycle():
    t = _t()
    never_stuck = np.zeros_like(t)
    fund = 100.0 * np.sin(2 * np.pi * f0 * t)
    saturated = _start(t, fund + 1.5 * np.sin(2 * np.pi * 3 * f0 * t))  # 3rd harmonic 1.5e-2
    v = V.time_domain_verdict(t, saturated, never_stuck)
    assert v.verdict == "limit cycle" and v.unstable and not v.sticks_late
    assert v.harmonic == pytest.approx(1.5e-2, rel=0.05)
    # the same envelope without the harmonic is a neutral linear mode: marginal
    neutral = V.time_domain_verdict(t, _start(t, fund), never_stuck)
    assert neutral.verdict == "marginal" and neutral.harmonic < V.HARMONIC_LEVEL / 100
    # a harmonic on a growing or decaying envelope is not saturation: the rate decides
    for g, word in ((+1.0, "growing"), (-1.0, "decaying")):
        x = np.exp(g * t) * (fund + 1.5 * np.sin(2 * np.pi * 3 * f0 * t))
        assert V.time_domain_verdict(t, x, never_stuck).verdict == word


def test_a_died_out_signal_is_not_read_for_harmonics():
    """Round-off late in a run whose start was large: its spectrum is noise, whatever it shows."""
    t = _t()
    rng = np.random.default_rng(1)
    x = np.where(t < 0.05, 100.0 * np.sin(2 * np.pi * f0 * t), 0.0) + 1e-9 * rng.standard_normal(t.size)
    v = V.time_domain_verdict(t, x, np.zeros_like(t))
    assert v.harmonic is None and v.verdict != "limit cycle"


def test_delta_above_one_brake_saturates_in_pure_slip_and_agrees(native_fmu):
    """The report's brake (25 rpm, 800 N): eigenvalues unstable, the run from rest a steady
    oscillation that never sticks late, read as a limit cycle, in agreement."""
    g = linear.growth_rate(F_N, RPM_, PURE_SLIP)
    assert V.eigen_verdict(g) == "unstable" and g > 10 * V.MARGINAL_RATE
    with FMURunner(native_fmu) as runner:
        v, res = run_verdict(runner, F_N, RPM_, PURE_SLIP)
    t, a = res["time"], res["a_y1"]
    late = t >= t[-1] - V.LATE_WINDOW
    assert v.stick_fraction == 0.0  # pure slip: no stick-slip saturation to see
    assert abs(v.late_rate) < V.TD_RATE  # saturated: a linear mode at g would grow e^(g 2.5 s)
    assert metrics.rms(a[late]) > 50.0  # m/s2: sustained, far from died out
    assert v.verdict == "limit cycle"
    assert v.harmonic > 3 * V.HARMONIC_LEVEL
    assert V.agreement(V.eigen_verdict(g), v.verdict) == "agree"


def test_the_papers_marginal_cell_stays_a_neutral_linear_mode(native_fmu):
    """150 rpm, 800 N of the paper's brake (growth rate +0.033 1/s): a steady envelope in pure
    slip too, but linear (its delta = 1 law barely curves over the swing): marginal."""
    with FMURunner(native_fmu) as runner:
        v, _ = run_verdict(runner, 800.0, 150.0, DEFAULT)
    assert v.stick_fraction == 0.0 and abs(v.late_rate) < V.TD_RATE
    assert v.harmonic < V.HARMONIC_LEVEL / 2
    assert v.verdict == "marginal"
