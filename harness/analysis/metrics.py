"""Physics metrics of vibration signals: RMS, dominant frequency, envelope growth, RMS error.

fmpy's tube comparison is loose for oscillating signals (a 25 % friction change
passes it); these metrics catch a 5 % stiffness change.
"""
from __future__ import annotations

import numpy as np

from harness.errors import UsageError


def window(t: np.ndarray, x: np.ndarray, t0: float, t1: float | None = None) -> np.ndarray:
    """Samples of x with t0 <= t <= t1."""
    t = np.asarray(t)
    m = t >= t0 - 1e-12
    if t1 is not None:
        m &= t <= t1 + 1e-12
    return np.asarray(x)[m]


def rms(x: np.ndarray) -> float:
    """Root mean square of the samples."""
    x = np.asarray(x, dtype=float)
    return float(np.sqrt(np.mean(x * x))) if x.size else float("nan")


#: RMS about the mean, as a fraction of friction_acceleration, at or below which samples of an
#: acceleration hold no vibration to measure: a run started at its equilibrium holds round-off
#: of 1e-15 to 4e-15 of it (the paper's three cases, 5 s), the smallest vibration the paper's
#: runs from rest leave after 3 s is 1.2e-5 of it (250 rpm, 300 N): the level is a factor
#: 1e5 above the one and 1e4 below the other
NEGLIGIBLE = 1e-9


def friction_acceleration(F: float, p) -> float:
    """mu_s F / min(m1, m2) [m/s2]: the largest tangential acceleration friction gives a
    lining at clamp force F [N] on brake p (physics.Parameters), the scale of a_y1 in a run."""
    from discbrake7dof.physics import static_mu

    return static_mu(p) * max(float(F), 0.0) / min(p.m1, p.m2)


def no_vibration(x: np.ndarray, scale: float) -> bool:
    """True where samples x of an acceleration [m/s2] hold no vibration to measure: their
    RMS about their mean is at most NEGLIGIBLE x scale [m/s2] (the run's own scale,
    friction_acceleration), or there are no samples. Its frequency and growth would be read
    from round-off: the one test of the verbs that print them (run, drag)."""
    x = np.asarray(x, dtype=float)
    return True if x.size == 0 else negligible(rms(x - x.mean()), scale)


def negligible(rms_value: float, scale: float) -> bool:
    """True where an RMS about the mean [m/s2] is no vibration to measure: at most NEGLIGIBLE
    x scale [m/s2] (no_vibration on an RMS already taken)."""
    return bool(rms_value <= NEGLIGIBLE * scale)


def dominant_frequency(t: np.ndarray, x: np.ndarray) -> float:
    """Frequency of the largest spectral peak [Hz], refined below the FFT bin width.

    Mean removed, Hann window, 8x zero padding, then a parabolic fit through the
    log-magnitudes of the peak bin and its neighbours.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if x.size < 8:
        return float("nan")
    dt = float(np.median(np.diff(t)))
    sig = (x - x.mean()) * np.hanning(x.size)
    n = 8 * x.size
    spec = np.abs(np.fft.rfft(sig, n))
    spec[0] = 0.0
    k = int(np.argmax(spec))
    if spec[k] == 0.0:
        return 0.0
    if 0 < k < spec.size - 1:
        a, b, c = np.log(spec[k - 1:k + 2] + 1e-300)
        denom = a - 2 * b + c
        k = k + (0.5 * (a - c) / denom if denom != 0 else 0.0)
    return float(k / (n * dt))


def harmonic_ratio(t: np.ndarray, x: np.ndarray, n: int = 3) -> float:
    """Spectral peak of x at n times its dominant frequency over the dominant peak [-].

    The spectrum of dominant_frequency (mean removed, Hann window, 8x zero padding); the
    harmonic's peak is the largest magnitude within the Hann main lobe (+-2 bins of the
    unpadded transform) around n x the dominant bin. A linear oscillation has none (its
    ratio is the window's leakage, ~1e-7 a few hundred hertz off); a nonlinear force
    (friction far from its operating slip) makes them. nan if x has fewer than 8 samples,
    no oscillation (an all-constant x) or the harmonic's lobe lies above the Nyquist
    frequency of the sampling.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if x.size < 8 or n < 2:
        return float("nan")
    sig = (x - x.mean()) * np.hanning(x.size)
    pad = 8
    spec = np.abs(np.fft.rfft(sig, pad * x.size))
    spec[0] = 0.0
    k = int(np.argmax(spec))
    lobe = 2 * pad
    c = n * k
    if spec[k] == 0.0 or c + lobe >= spec.size:
        return float("nan")
    return float(spec[c - lobe:c + lobe + 1].max() / spec[k])


def envelope(t: np.ndarray, x: np.ndarray, window: float, step: float | None = None):
    """The envelope of x: RMS about the window mean in windows of ``window`` s.

    Windows [c - window/2, c + window/2) centred at c = t[0] + window/2, + step, ...
    (step default: window, i.e. windows side by side), each inside the signal.
    Returns (centres [s], rms). For a sine of whole periods per window the RMS is the
    amplitude / sqrt(2); for exp(g t) sin(w t) it follows exp(g c).
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    step = window if step is None else step
    if not (window > 0 and step > 0):
        raise UsageError(f"envelope window {window!r} s and step {step!r} s must be > 0")
    if t.size < 2 or t[-1] - t[0] < window:
        raise UsageError(f"signal of {t[-1] - t[0] if t.size else 0} s is shorter than the "
                         f"window {window} s")
    centres = np.arange(t[0] + window / 2, t[-1] - window / 2 + 1e-12, step)
    lo = np.searchsorted(t, centres - window / 2 - 1e-12)
    hi = np.searchsorted(t, centres + window / 2 - 1e-12)
    # cumulative sums give window means of x and x^2 in O(n); x is shifted by its mean
    # first so the difference of the sums does not lose the small variance of a large offset
    xs = x - x.mean()
    c1 = np.concatenate([[0.0], np.cumsum(xs)])
    c2 = np.concatenate([[0.0], np.cumsum(xs * xs)])
    n = np.maximum(hi - lo, 1)
    mean = (c1[hi] - c1[lo]) / n
    var = np.maximum((c2[hi] - c2[lo]) / n - mean * mean, 0.0)
    return centres, np.sqrt(var)


def _log_slope(c: np.ndarray, r: np.ndarray) -> float:
    """Least-squares slope of log(r) over c, windows with r = 0 left out; nan if < 2 remain."""
    m = r > 0
    if np.count_nonzero(m) < 2:
        return float("nan")
    cs, ls = c[m], np.log(r[m])
    cm = cs - cs.mean()
    return float(np.dot(cm, ls - ls.mean()) / np.dot(cm, cm))


def envelope_rate(t: np.ndarray, x: np.ndarray, t0: float | None = None, t1: float | None = None,
                  window: float = 0.05, step: float | None = None) -> float:
    """Exponential growth rate of the envelope of x over [t0, t1] [1/s] (negative: decay).

    The least-squares slope of log(envelope(x, window, step)) over the window centres:
    the one envelope-growth measure of the project (time-domain verdicts, drags, stops).
    nan if [t0, t1] holds fewer than two windows.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    m = np.ones(t.shape, dtype=bool)
    if t0 is not None:
        m &= t >= t0 - 1e-12
    if t1 is not None:
        m &= t <= t1 + 1e-12
    if np.count_nonzero(m) < 2 or t[m][-1] - t[m][0] < window:
        return float("nan")
    c, r = envelope(t[m], x[m], window, step)
    return _log_slope(c, r)


def envelope_rate_series(t: np.ndarray, x: np.ndarray, window: float = 0.04, span: float = 0.3,
                         step: float = 0.005):
    """The envelope growth rate as it changes in time: (centres [s], rate [1/s]).

    envelope(x, window, step), then at each centre the least-squares slope of its log
    over ``span`` s around it (the slope envelope_rate fits, taken locally).
    """
    c, r = envelope(t, x, window, step)
    half = max(int(round(span / step / 2)), 1)
    centres = c[half:len(c) - half]
    rates = np.array([_log_slope(c[k - half:k + half + 1], r[k - half:k + half + 1])
                      for k in range(half, len(c) - half)])
    return centres, rates


def growth_rate(t: np.ndarray, x: np.ndarray, n_windows: int = 10) -> float:
    """envelope_rate over the whole signal in n_windows equal windows [1/s]."""
    t = np.asarray(t, dtype=float)
    return envelope_rate(t, x, window=(t[-1] - t[0]) / n_windows * (1 - 1e-9))


def normalized_rms_error(x: np.ndarray, ref: np.ndarray) -> float:
    """RMS(x - ref) / RMS(ref)."""
    x = np.asarray(x, dtype=float)
    ref = np.asarray(ref, dtype=float)
    r = rms(ref)
    return rms(x - ref) / r if r > 0 else float(rms(x - ref))


def relative_difference(a: float, b: float) -> float:
    """|a - b| / |b|."""
    return abs(a - b) / abs(b) if b != 0 else abs(a - b)
