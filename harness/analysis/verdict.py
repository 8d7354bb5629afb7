"""The time-domain verdict of a run from rest, and how it is set beside the eigenvalues.

One verdict for every time-domain check of the project (the stability verb's FMU sweep,
harness.analysis.time_domain, and the uncertainty verb's confirmation runs): the envelope
of a_y1 (harness.analysis.metrics.envelope_rate: least-squares slope of log RMS in
ENVELOPE_WINDOW windows) and whether a lining still sticks late in the run.

    limit cycle: a lining sticks in the last LATE_WINDOW s and the envelope over the last
                 second no longer decays faster than TD_RATE (stick-slip saturation), or
                 no lining sticks there but the envelope over the last second neither grows
                 nor decays faster than TD_RATE at an amplitude that is far from died out
                 (SUSTAINED_LEVEL of the first envelope window) and carries the odd harmonic
                 of a nonlinear friction force (third harmonic >= HARMONIC_LEVEL of the
                 fundamental): a saturated self-excited oscillation in pure slip, as a
                 friction law with delta > 1 makes it (its slope vanishes at zero slip)
    growing:     envelope rate over [fit_start, end] > rate_threshold
    decaying:    envelope rate over [fit_start, end] < -rate_threshold
    marginal:    otherwise

``eigen_verdict`` puts the eigenvalue growth rate in the same words with a marginal band,
and ``agreement`` compares the two. The stability sweep asks whether a mode shows within
its 3 s run (rate_threshold TD_RATE, marginal band MARGINAL_RATE); the uncertainty
confirmation, whose runs are drawn next to the boundary on purpose, asks whether the fitted
rate has the sign of the eigenvalue growth rate (rate_threshold 0, marginal band ZERO_TOL).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from discbrake7dof.stability import ZERO_TOL

from harness.analysis import metrics

#: start of the envelope fit [s]: after the step transient of the fast modes
FIT_START = 0.5
#: length of the stability sweep's runs [s] (the paper's 3 s), which sets the marginal band
RUN_LENGTH = 3.0
#: envelope window [s]: about four periods of the 77 Hz in-phase y-mode
ENVELOPE_WINDOW = 0.05
#: a mode counts as showing within the run when its amplitude changes by at least this
#: factor over [FIT_START, RUN_LENGTH]. The fitted envelope rate itself is precise (in the
#: linear regime it matches the eigenvalue growth rate to about 0.003 1/s), but a verdict
#: should be visible in the signal, not only in a fitted slope, and near the boundary the
#: nonlinearity can take over first: at low disc speed the step load makes the linings
#: stick from the start (15 rpm, 500 N: g = +0.25 1/s, first stick at 0.4 ms, a saturated
#: stick-slip cycle whose RMS grows only from 60 to 65 m/s2 over 3 s), so a weakly unstable
#: cell need not grow exponentially within the run.
ENVELOPE_FACTOR = 2.0
#: |eigenvalue growth rate| [1/s] below which a cell is "marginal": exp(|g| * 2.5 s) < 2,
#: i.e. |g| < ln 2 / 2.5 s = 0.277 1/s
MARGINAL_RATE = math.log(ENVELOPE_FACTOR) / (RUN_LENGTH - FIT_START)
#: envelope rate [1/s] the sweep needs for "growing" / "decaying": half of MARGINAL_RATE (a
#: factor sqrt 2 over the window), so that a decided cell just outside the marginal band is
#: not thrown back into it by a slightly lower measured rate; also the decay a stick-slip
#: limit cycle may show late in the run
TD_RATE = 0.5 * MARGINAL_RATE
#: last part of the run [s] examined for stick phases (a stick-slip limit cycle)
LATE_WINDOW = 0.5
#: third harmonic of a_y1 over its fundamental [-] (metrics.harmonic_ratio, last second of
#: the run) from which a steady envelope without sticking is a saturated, nonlinear
#: oscillation rather than a neutral linear mode. A linear oscillation has none: the paper's
#: decaying cells show the window's leakage (1e-7 to 2e-5), its marginal and slowly growing
#: cells in pure slip the weak curvature of its delta = 1 friction law (at most 5.4e-4, at
#: 100 rpm / 700 N; 4.8e-4 at 250 rpm / 1200 N, the highest with a steady envelope). The
#: pure-slip limit cycle of a delta = 1.6 brake (tests/test_verdict_pure_slip.py: 25 rpm,
#: 800 N) shows 1.4e-2, its stick-slip cycles 0.2 to 1: the threshold lies a factor 4 above
#: the paper's cells and 7 below that limit cycle
HARMONIC_LEVEL = 2e-3
#: a steady envelope is a sustained oscillation, not a died-out one, while its RMS over the
#: last LATE_WINDOW s is at least this fraction of the first envelope window's (the step
#: response of the start from rest): the pure-slip limit cycle above keeps 0.42 of it; a
#: signal 100 times below its start has no harmonics to read above round-off
SUSTAINED_LEVEL = 1e-2
#: the shortest run [s] a verdict can judge: the envelope fit from FIT_START over at least four
#: envelope windows (shorter runs fit a rate to noise or to nothing: nan)
MIN_RUN = FIT_START + 4 * ENVELOPE_WINDOW
#: the longest output interval [s] a verdict reads the envelope from: 25 samples per envelope
#: window (six per period of the 78 Hz in-phase mode; coarser samples miss its peaks)
MAX_OUTPUT_INTERVAL = ENVELOPE_WINDOW / 25
#: output interval [s] of uncertainty's confirmation runs
CONFIRM_OUTPUT_INTERVAL = 1e-3


def check_span(stop_time: float, output_interval: float, options: str = "--stop-time") -> None:
    """UsageError for a run a time-domain verdict cannot judge: shorter than MIN_RUN [s] or
    sampled coarser than MAX_OUTPUT_INTERVAL [s] (options: how the user gave the run length)."""
    from harness.errors import UsageError

    if not stop_time > MIN_RUN:
        raise UsageError(f"{options} {stop_time:g} s is too short for a time-domain verdict: "
                         f"the envelope is fitted from {FIT_START:g} s over at least "
                         f"{4 * ENVELOPE_WINDOW:g} s, so the run must end after {MIN_RUN:g} s")
    if not output_interval <= MAX_OUTPUT_INTERVAL:
        raise UsageError(f"--output-interval {output_interval:g} s is too coarse for a time-domain "
                         f"verdict: at most {MAX_OUTPUT_INTERVAL:g} s (25 samples per "
                         f"{ENVELOPE_WINDOW:g} s envelope window)")

#: time-domain verdicts that mean "unstable"
UNSTABLE = ("growing", "limit cycle")


@dataclass(frozen=True)
class Verdict:
    """What a run from rest shows: verdict, envelope rates [1/s], late stick fraction [-],
    third harmonic of a_y1 over its fundamental in the last second [-] (None: not read: a
    lining sticks late, the envelope is not steady or has died out, or 3 f lies above the
    Nyquist frequency)."""

    verdict: str
    rate: float
    late_rate: float
    stick_fraction: float
    harmonic: Optional[float] = None

    @property
    def unstable(self) -> bool:
        return self.verdict in UNSTABLE

    @property
    def sticks_late(self) -> bool:
        return self.stick_fraction > 0


def time_domain_verdict(t: np.ndarray, a: np.ndarray, stuck: np.ndarray,
                        fit_start: float = FIT_START, rate_threshold: float = TD_RATE) -> Verdict:
    """Classify a run from rest by its a_y1 envelope (stuck: 0/1 flags of either lining)."""
    t = np.asarray(t, dtype=float)
    a = np.asarray(a, dtype=float)
    t_end = float(t[-1])
    rate = metrics.envelope_rate(t, a, fit_start, t_end, window=ENVELOPE_WINDOW)
    late_rate = metrics.envelope_rate(t, a, max(t_end - 1.0, fit_start), t_end,
                                      window=ENVELOPE_WINDOW)
    late = t >= t_end - LATE_WINDOW
    stick_fraction = float(np.mean(np.asarray(stuck)[late] > 0)) if np.any(late) else 0.0
    harmonic = None
    if stick_fraction == 0 and abs(late_rate) <= TD_RATE:
        harmonic = _sustained_harmonic(t, a, late, fit_start)
    if stick_fraction > 0 and late_rate > -TD_RATE:
        verdict = "limit cycle"
    elif harmonic is not None and harmonic >= HARMONIC_LEVEL:
        verdict = "limit cycle"
    elif rate > rate_threshold:
        verdict = "growing"
    elif rate < -rate_threshold:
        verdict = "decaying"
    else:
        verdict = "marginal"
    return Verdict(verdict, rate, late_rate, stick_fraction, harmonic)


def _sustained_harmonic(t: np.ndarray, a: np.ndarray, late: np.ndarray,
                        fit_start: float) -> Optional[float]:
    """Third harmonic of a over its fundamental over the late envelope fit's span (the last
    second, from fit_start at the earliest) [-], or None where the RMS about the mean over the
    last LATE_WINDOW s (late) is below SUSTAINED_LEVEL of the first ENVELOPE_WINDOW's: a
    died-out signal's harmonics are round-off, not friction."""
    first = metrics.window(t, a, float(t[0]), float(t[0]) + ENVELOPE_WINDOW)
    level = metrics.rms(first - first.mean())
    a_late = a[late]
    if not (level > 0 and metrics.rms(a_late - a_late.mean()) >= SUSTAINED_LEVEL * level):
        return None
    span = t >= max(float(t[-1]) - 1.0, fit_start)
    h = metrics.harmonic_ratio(t[span], a[span])
    return h if math.isfinite(h) else None


def eigen_verdict(growth_rate: float, marginal_rate: float = MARGINAL_RATE) -> str:
    """'unstable', 'stable' or 'marginal' (|growth rate| within the marginal band)."""
    if growth_rate > marginal_rate:
        return "unstable"
    if growth_rate < -marginal_rate:
        return "stable"
    return "marginal"


def agreement(eigen: str, td: str) -> str:
    """'agree', 'disagree' or 'marginal' (the eigenvalue growth rate is in the marginal band).

    A failed run ('failed') disagrees.
    """
    if td == "failed":
        return "disagree"
    if eigen == "marginal":
        return "marginal"
    if eigen == "unstable":
        return "agree" if td in UNSTABLE else "disagree"
    return "agree" if td == "decaying" else "disagree"
