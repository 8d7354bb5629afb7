"""System-level manoeuvres of the brake FMU: an SAE J2521-like deceleration stop and drags.

The inputs reach the FMU through fmpy's input signals (a structured array with
'time', 'brake_pressure', 'disc_speed', linearly interpolated by fmpy).

Analysis only; its CSVs and figures are written by harness.presentation.stop_and_drag.

Where the vibration starts to grow is read from the time-domain envelope alone,
then set beside the eigenvalue analysis (harness.analysis.linear) at the same pressure:

* envelope: RMS of a_y1 (window mean removed) in short sliding windows
  (harness.analysis.metrics.envelope, 40 ms, about three periods of the 77 Hz in-phase
  y-mode, every 5 ms);
* envelope growth rate: least-squares slope of log(RMS) over a longer sliding
  span (metrics.envelope_rate_series, 0.3 s) [1/s]. For a slowly varying operating point this slope
  follows the largest real part of the eigenvalues at the current speed
  (checked: within 0.02 1/s along the default stop), so the envelope has its
  minimum, and the slope crosses zero, where the equilibrium turns unstable;
* onset speed of a stop: the disc speed at the first upward zero crossing of
  the envelope growth rate after the start-up transient;
* onset speed of a drag sweep: constant-speed drags at several speeds, the
  envelope growth rate of each, and the speed where it changes sign (linear
  interpolation between neighbouring drags);
* critical speed: harness.analysis.boundary.critical_speed (0.0 if stable at vanishing
  speed, math.inf if unstable up to its rpm_max), said in words where it is not a speed
  (critical_speed_words: "stable at every speed up to 10000 rpm: no critical speed").
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from discbrake7dof.physics import Parameters

from harness import units
from harness.analysis import linear, metrics
from harness.analysis.boundary import F_MAX, RPM_MAX, critical_speed, ordered_real_part
from harness.paper import ROLLING_RADIUS
from harness.simulation.fmu import FMURunner
from harness.errors import UsageError

#: the defaults (the paper's dynamometer stop, the envelope windows, the drag speeds) live in
#: harness.analysis.braking_defaults, which the command line reads without importing numpy
from harness.analysis.braking_defaults import (  # noqa: E402,F401  (re-exported)
    DRAG_RPMS, ENVELOPE_SPAN, ENVELOPE_STEP, ENVELOPE_WINDOW, STOP_DURATION, STOP_PRESSURE,
    STOP_SPEED_KMH)

SIGNAL_DTYPE = [("time", float), ("brake_pressure", float), ("disc_speed", float)]


# --------------------------------------------------------------------------- inputs

STOP_OUTPUTS = ("a_y1", "a_y2", "a_yc", "a_x1", "Ff1", "Ff2", "brake_torque", "clamp_force",
                "stuck1", "stuck2")
"""What a stop records: its disc speed changes every step, so recording the FMU's live
eigenvalue outputs as well would form them every step (harness.analysis.linear gives the
growth rates the onset is compared with)."""


DRAG_OUTPUTS = ("a_y1", "stuck1")
"""What a drag records: its envelope growth, frequency and late RMS come from a_y1, its
stick fraction from stuck1 (the eigenvalues come from harness.analysis.linear, not from the
FMU's live eigenvalue outputs, which it would form every step if they were recorded)."""


def stop_signals(pressure: float = STOP_PRESSURE, v0_kmh: float = STOP_SPEED_KMH,
                 duration: float = STOP_DURATION, rolling_radius: float = ROLLING_RADIUS,
                 stop_time: float | None = None) -> np.ndarray:
    """Input signals of a stop: constant pressure, disc speed falling linearly to 0.

    After ``duration`` the disc is held at rest until stop_time (default: duration).
    """
    for name, v in (("pressure", pressure), ("v0_kmh", v0_kmh), ("duration", duration),
                    ("rolling_radius", rolling_radius)):
        if not (math.isfinite(v) and v > 0):
            raise UsageError(f"{name} must be finite and > 0, got {v!r}")
    stop_time = duration if stop_time is None else stop_time
    if stop_time < duration:
        raise UsageError(f"stop_time {stop_time!r} must not be before the end of the stop {duration!r}")
    w0 = units.rad_s_from_kmh(v0_kmh, rolling_radius)
    rows = [(0.0, pressure, w0), (duration, pressure, 0.0)]
    if stop_time > duration:
        rows.append((stop_time, pressure, 0.0))
    return np.array(rows, dtype=SIGNAL_DTYPE)


# --------------------------------------------------------------------------- onset

def first_upward_crossing(x: np.ndarray, y: np.ndarray, after: float = -math.inf) -> float:
    """x where y first crosses zero from below (linear interpolation) with x >= after; nan if none."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    for k in range(len(x) - 1):
        if x[k] < after:
            continue
        if y[k] < 0.0 <= y[k + 1]:
            return float(x[k] - y[k] * (x[k + 1] - x[k]) / (y[k + 1] - y[k]))
    return math.nan


def brake_critical_speed(F: float, p: Parameters) -> float:
    """boundary.critical_speed(F, p=p) [rpm] through the friction-slope family where it holds
    (boundary.SlopeFamily: the same root to brentq's tolerance, about 1e-10 rpm here, without
    importing scipy.optimize, which cost a drag or a stop 0.7 s), the direct brentq otherwise."""
    from harness.analysis.boundary import SlopeFamily

    fam = SlopeFamily.of(p)
    return fam.critical_speed(F) if fam is not None else critical_speed(F, p=p)


# --------------------------------------------------------------------------- words

#: speeds [rpm] scanned to say that a brake with no critical speed is stable at every speed
_SCAN = np.linspace(0.0, RPM_MAX, 1001)


def unstable_band(F: float, p: Parameters, level: int = 2) -> tuple[float, float] | None:
    """(lowest, highest) scanned speed [rpm, 0..boundary.RPM_MAX in 10 rpm steps] at which
    n_unstable >= level at clamp force F [N] (sliding linearization), or None."""
    bad = [v for v in _SCAN if ordered_real_part(F, float(v), level, p=p) > 0.0]
    return (float(bad[0]), float(bad[-1])) if bad else None


def critical_speed_words(rpm_crit: float, F: float | None = None, p: Parameters | None = None,
                         rolling_radius: float | None = None, level: int = 2,
                         label: str = "critical speed") -> str:
    """The critical speed [rpm] (boundary.critical_speed's value) as a clause: "critical
    speed 125.0 rpm" when there is one, else what is the case ("stable at every speed up to
    10000 rpm: no critical speed"; with F and p the speeds are scanned, so that a brake stable
    at vanishing speed but unstable in a band of speeds is not called stable)."""
    if math.isfinite(rpm_crit) and rpm_crit > 0.0:
        kmh = (f" ({units.kmh_from_rpm(rpm_crit, rolling_radius):.1f} km/h)"
               if rolling_radius else "")
        return f"{label} {rpm_crit:.1f} rpm{kmh}"
    if rpm_crit == math.inf:
        return f"unstable at every speed up to {RPM_MAX:g} rpm: no {label}"
    if math.isnan(rpm_crit):
        return (f"no {label} (undefined with delta < 1: the friction slope is unbounded at "
                "vanishing speed)")
    band = unstable_band(F, p, level) if p is not None and F is not None else None
    if band:
        return (f"stable at vanishing speed but unstable from about {band[0]:.0f} to "
                f"{band[1]:.0f} rpm: no {label} below which it is unstable")
    if p is None or F is None:
        return f"stable at vanishing speed: no {label}"
    return f"stable at every speed up to {RPM_MAX:g} rpm: no {label}"


def critical_force_words(F_crit: float, label: str = "critical force") -> str:
    """The critical clamp force [N] (boundary.critical_force's value) as a clause."""
    if math.isfinite(F_crit) and F_crit > 0.0:
        return f"{label} {F_crit:.6g} N"
    if F_crit == math.inf:
        return f"stable at every clamp force up to {F_MAX:g} N: no {label}"
    if F_crit == 0.0:
        return f"unstable already at 0 N: no {label}"
    return f"no {label} (undefined)"


def relative_difference(onset_rpm: float, critical_rpm: float) -> float | None:
    """(onset - critical) / critical, or None when either is not a finite speed > 0."""
    if math.isfinite(onset_rpm) and math.isfinite(critical_rpm) and critical_rpm > 0.0:
        return (onset_rpm - critical_rpm) / critical_rpm
    return None


# --------------------------------------------------------------------------- stop

@dataclass
class StopResult:
    """A deceleration stop: the FMU result and what the envelope and eigenvalues say."""

    pressure: float
    clamp_force: float
    v0_kmh: float
    duration: float
    rolling_radius: float
    result: np.ndarray
    env_t: np.ndarray
    env_growth: np.ndarray
    onset_time: float
    onset_rpm: float
    critical_rpm: float
    linear_growth: np.ndarray = field(repr=False, default=None)
    #: the critical speed in words (critical_speed_words with the brake), set by run_stop
    critical_text: str = ""

    @property
    def onset_kmh(self) -> float:
        return units.kmh_from_rpm(self.onset_rpm, self.rolling_radius)

    @property
    def critical_kmh(self) -> float:
        return units.kmh_from_rpm(self.critical_rpm, self.rolling_radius)

    def summary(self) -> str:
        head = (f"stop {self.pressure / 1e6:g} MPa (F = {self.clamp_force:.0f} N) from "
                f"{self.v0_kmh:g} km/h in {self.duration:g} s: ")
        if math.isfinite(self.onset_rpm):
            onset = (f"vibration starts to grow at {self.onset_rpm:.1f} rpm ({self.onset_kmh:.1f} "
                     f"km/h, t = {self.onset_time:.3f} s)")
        else:
            onset = "no onset within the stop (the vibration does not start to grow)"
        crit = self.critical_text or critical_speed_words(
            self.critical_rpm, rolling_radius=self.rolling_radius,
            label="eigenvalue critical speed")
        rel = relative_difference(self.onset_rpm, self.critical_rpm)
        return (head + onset + f"; {crit}"
                + (f"; difference {100 * rel:+.1f} %" if rel is not None else ""))


def speed_at(t: float, v0_rpm: float, duration: float) -> float:
    return max(v0_rpm * (1.0 - t / duration), 0.0)


def run_stop(runner: FMURunner, pressure: float = STOP_PRESSURE, v0_kmh: float = STOP_SPEED_KMH,
             duration: float = STOP_DURATION, rolling_radius: float = ROLLING_RADIUS,
             output_interval: float = 1e-4, *, p: Parameters,
             settings: Mapping[str, float] | None = None,
             skip: float = 0.3, window: float = ENVELOPE_WINDOW,
             span: float = ENVELOPE_SPAN, steps_per_output: int = 1) -> StopResult:
    """Run a stop of brake p through the FMU and locate the onset of growth (see module
    docstring). settings: FMU settings (max_step).

    skip: start-up transient [s] (the pressure step at t = 0) ignored by the onset search.
    steps_per_output: communication steps per output interval (harness.simulation.held_inputs).
    """
    from harness.operating_point import parameter_start_values, split_overrides

    start = {**parameter_start_values(p), **split_overrides(settings)[1]}
    signals = stop_signals(pressure, v0_kmh, duration, rolling_radius)
    res = runner.run(start, stop_time=duration, output_interval=output_interval,
                     input_signals=signals, steps_per_output=steps_per_output,
                     outputs=STOP_OUTPUTS)
    t = res["time"]
    c, g = metrics.envelope_rate_series(t, res["a_y1"], window=window, span=span,
                                        step=ENVELOPE_STEP)
    v0_rpm = units.rpm_from_kmh(v0_kmh, rolling_radius)
    onset_t = first_upward_crossing(c, g, after=skip)
    onset_rpm = speed_at(onset_t, v0_rpm, duration) if math.isfinite(onset_t) else math.nan
    F = units.force_from_pressure(pressure, p)
    lin = np.array([linear.growth_rate(F, speed_at(tc, v0_rpm, duration), p) for tc in c])
    crit = brake_critical_speed(F, p)
    return StopResult(pressure=pressure, clamp_force=F, v0_kmh=v0_kmh, duration=duration,
                      rolling_radius=rolling_radius, result=res, env_t=c, env_growth=g,
                      onset_time=onset_t, onset_rpm=onset_rpm,
                      critical_rpm=crit,
                      linear_growth=lin,
                      critical_text=critical_speed_words(crit, F, p, rolling_radius,
                                                         label="eigenvalue critical speed"))


# --------------------------------------------------------------------------- drag

@dataclass
class DragPoint:
    rpm: float
    growth: float          # envelope growth rate of a_y1 after the transient [1/s]
    linear_growth: float   # largest real part of the eigenvalues [1/s]
    n_unstable: int
    frequency: float       # dominant frequency of a_y1 late in the run [Hz]
    rms_late: float        # RMS of a_y1 over the last 0.2 s [m/s2]
    stick_fraction: float  # share of the last 0.2 s with the inner lining stuck (limit cycle)


@dataclass
class DragSweep:
    pressure: float
    clamp_force: float
    points: list
    onset_rpm: float
    critical_rpm: float
    results: list = field(repr=False, default_factory=list)
    params: Parameters = field(kw_only=True)

    def summary(self) -> str:
        """One line: the onset of the drags the search read (onset_drags), the drags it left
        out and why, and the eigenvalue critical speed beside it."""
        head = f"drag sweep {self.pressure / 1e6:g} MPa (F = {self.clamp_force:.0f} N): "
        searched = onset_drags(self.points)
        left = [pt for pt in self.points if pt not in searched]
        if math.isfinite(self.onset_rpm):
            onset = f"envelope growth changes sign at {self.onset_rpm:.1f} rpm"
        elif len(searched) >= 2:
            r = [pt.rpm for pt in searched]
            which = "of the drags without a limit cycle " if left else ""
            onset = (f"envelope growth {which}does not change sign from growing to decaying "
                     f"between {min(r):g} and {max(r):g} rpm: no onset within the drags")
        elif self.points:
            onset = (f"{len(searched)} drag{'' if len(searched) == 1 else 's'} without a limit "
                     "cycle: no sign change of the envelope growth to search, no onset within "
                     "the drags")
        else:
            onset = "no drags: no onset"
        if left:
            onset += (f"; left out of the onset search: {_rpm_list(left)}, a stick-slip limit "
                      "cycle (unstable, its envelope growth saturated: no rate to interpolate)")
            bracket = _limit_cycle_bracket(self.points) if not math.isfinite(self.onset_rpm) \
                else None
            if bracket:
                onset += (f"; the limit cycle at {bracket[0]:g} rpm and the decay at "
                          f"{bracket[1]:g} rpm put the onset between them")
        crit = critical_speed_words(self.critical_rpm, self.clamp_force, self.params,
                                    label="eigenvalue critical speed")
        rel = relative_difference(self.onset_rpm, self.critical_rpm)
        return (head + onset + f"; {crit}"
                + (f"; difference {100 * rel:+.1f} %" if rel is not None else ""))


def _rpm_list(points) -> str:
    """'the drag at 50 rpm' / 'the drags at 25, 50 rpm'."""
    s = "s" if len(points) > 1 else ""
    return f"the drag{s} at {', '.join(f'{pt.rpm:g}' for pt in points)} rpm"


def onset_drags(points: Sequence[DragPoint]) -> list:
    """The drags the onset search reads, in speed order: those that did not reach the
    stick-slip limit cycle. A limit cycle's envelope is saturated (its growth ~ 0 or what is
    left of the run-up): it is unstable but carries no growth rate to interpolate."""
    return [pt for pt in points if pt.stick_fraction == 0.0]


def drag_onset(points: Sequence[DragPoint]) -> float:
    """Speed [rpm] where the envelope growth of onset_drags(points) (in speed order) changes
    sign from growing to decaying, by linear interpolation; the last such change; nan if none."""
    onset = math.nan
    searched = onset_drags(points)
    for a, b in zip(searched[:-1], searched[1:]):  # growing below, decaying above
        if a.growth > 0.0 >= b.growth:
            onset = a.rpm + a.growth * (b.rpm - a.rpm) / (a.growth - b.growth)
    return onset


def _limit_cycle_bracket(points: Sequence[DragPoint]) -> tuple | None:
    """(rpm of a limit-cycle drag, rpm of the decaying drag next above it) [rpm], the last
    such pair in speed order, or None: where the onset lies when no rate is interpolated."""
    out = None
    for a, b in zip(points[:-1], points[1:]):
        if a.stick_fraction > 0.0 and b.stick_fraction == 0.0 and b.growth <= 0.0:
            out = (a.rpm, b.rpm)
    return out


def run_drag(runner: FMURunner, pressure: float, rpm: float, duration: float = 1.5,
             output_interval: float = 1e-4, *, p: Parameters,
             settings: Mapping[str, float] | None = None, skip: float = 0.3):
    """One drag of brake p from rest at constant pressure [Pa] and speed [rpm]: (DragPoint,
    FMU result); settings: FMU settings (max_step)."""
    if duration <= skip + 0.2:
        raise UsageError(f"drag duration {duration!r} s must exceed skip + 0.2 s = {skip + 0.2} s")
    from harness.operating_point import OperatingPoint

    if not (math.isfinite(pressure) and pressure >= 0):
        raise UsageError(f"pressure must be finite and >= 0, got {pressure!r}")
    op = OperatingPoint.of(pressure=pressure, rpm=rpm, overrides=settings, parameters=p)
    res = runner.run(op.start_values(), stop_time=duration, output_interval=output_interval,
                     outputs=list(DRAG_OUTPUTS))
    t, a = res["time"], res["a_y1"]
    growth = metrics.envelope_rate(t, a, t0=skip, window=ENVELOPE_WINDOW, step=ENVELOPE_STEP)
    spec = op.spectrum()
    tail = t >= t[-1] - 0.2
    return DragPoint(rpm=float(rpm), growth=growth, linear_growth=spec.growth_rate,
                     n_unstable=spec.n_unstable,
                     frequency=metrics.dominant_frequency(t[tail], a[tail]),
                     rms_late=metrics.rms(a[tail] - a[tail].mean()),
                     stick_fraction=float(np.mean(res["stuck1"][tail]))), res


def run_drag_sweep(runner: FMURunner, pressure: float = STOP_PRESSURE,
                   rpms: Sequence[float] = DRAG_RPMS, duration: float = 1.5,
                   output_interval: float = 1e-4, *, p: Parameters,
                   settings: Mapping[str, float] | None = None) -> DragSweep:
    """Drags of brake p at several speeds; onset = where the envelope growth changes sign
    from + to -."""
    rpms = sorted(float(r) for r in rpms)
    if not rpms:
        raise UsageError("give at least one drag speed")
    points, results = [], []
    for r in rpms:
        pt, res = run_drag(runner, pressure, r, duration, output_interval, p=p,
                           settings=settings)
        points.append(pt)
        results.append(res)
    F = units.force_from_pressure(pressure, p)
    return DragSweep(pressure=pressure, clamp_force=F, points=points,
                     onset_rpm=drag_onset(points),
                     critical_rpm=brake_critical_speed(F, p), results=results, params=p)
