"""Physics metrics of vibration signals: RMS, dominant frequency, growth rate, RMS error.

fmpy's tube comparison is loose for oscillating signals (a 25 % friction change
passes it); these metrics catch a 5 % stiffness change.
"""
from __future__ import annotations

import numpy as np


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


def growth_rate(t: np.ndarray, x: np.ndarray, n_windows: int = 10) -> float:
    """Exponential growth rate of the envelope [1/s] (negative: decay).

    The run is cut into n_windows equal windows; the slope of log(RMS) over the
    window centres is fitted by least squares.
    """
    t = np.asarray(t, dtype=float)
    return log_rms_slope(t, x, np.linspace(t[0], t[-1], n_windows + 1))


def log_rms_slope(t: np.ndarray, x: np.ndarray, edges: np.ndarray) -> float:
    """Least-squares slope of log(RMS about the mean) over windows [edges[i], edges[i+1]) [1/s]."""
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    centres, logs = [], []
    for a, b in zip(edges[:-1], edges[1:]):
        w = x[(t >= a) & (t < b)]
        r = rms(w - w.mean()) if w.size else 0.0
        if r > 0:
            centres.append(0.5 * (a + b))
            logs.append(np.log(r))
    if len(centres) < 2:
        return float("nan")
    return float(np.polyfit(centres, logs, 1)[0])


def normalized_rms_error(x: np.ndarray, ref: np.ndarray) -> float:
    """RMS(x - ref) / RMS(ref)."""
    x = np.asarray(x, dtype=float)
    ref = np.asarray(ref, dtype=float)
    r = rms(ref)
    return rms(x - ref) / r if r > 0 else float(rms(x - ref))


def relative_difference(a: float, b: float) -> float:
    """|a - b| / |b|."""
    return abs(a - b) / abs(b) if b != 0 else abs(a - b)
