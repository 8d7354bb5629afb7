"""Time histories and phase plots of the FMU, like the paper's Figures 4-9.

``run_history`` runs the FMU through fmpy (harness.simulation.fmu.FMURunner) at a constant
operating point or with time-varying inputs; ``write_history`` writes the fmpy
result as CSV (fmpy.util.write_csv), the acceleration time histories of y1, x1,
y2, x2, yc, the phase plots (velocity over displacement) of the same DOFs and the
spectrum of the tangential accelerations (Welch PSD of the final window beside the
linearization's unstable mode, and a spectrogram of the whole run) as PNG
(matplotlib, Agg), and a small summary.json.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

import numpy as np

from discbrake7dof import physics
from discbrake7dof.physics import DEFAULT as PAPER, RPM, Parameters

from harness.presentation import figures
from harness.analysis import linear, metrics
from harness.paper import PAPER_CASES
from harness.paths import ARTIFACTS, ensure_dir
from harness.errors import UsageError

#: the DOFs the paper plots (xc and xd stay at zero by symmetry)
PLOTTED = ("y1", "x1", "y2", "x2", "yc")
INPUT_COLUMNS = ("time", "brake_pressure", "disc_speed")
#: outputs requested from the FMU and written to the CSV (the plotted DOFs, friction, contact)
CSV_OUTPUTS = (tuple(f"a_{q}" for q in PLOTTED) + PLOTTED + tuple(f"v_{q}" for q in PLOTTED)
               + ("Ff1", "Ff2", "clamp_force", "stuck1", "stuck2"))

HISTORY_DIR = ARTIFACTS / "history"

#: RMS acceleration about the mean [m/s2] below which a signal has no dominant frequency
#: (summary.json reports null). In the paper's cases the final 0.5 s of the y-motion has
#: 0.9 m/s2 (stable case) to 670 m/s2 (limit cycle); the x-motion has decayed to rounding,
#: about 2e-12 m/s2, whose spectral peak means nothing
FREQUENCY_FLOOR = 1e-9


@dataclass
class HistoryCase:
    """What to run: a name, FMU start values, optional input table, span and step."""

    name: str
    title: str
    start_values: dict
    inputs: np.ndarray | None = None
    stop_time: float = 3.0
    output_interval: float = 1e-4
    F: float | None = None
    rpm: float | None = None
    parameters: Parameters = field(kw_only=True)   #: the brake the case runs (all of it)

    def equilibrium(self):
        """Eq. 9 at the (constant) operating point, or None for time-varying inputs."""
        if self.inputs is not None or self.F is None:
            return None
        return physics.equilibrium(self.F, self.rpm * RPM, self.parameters)


def point_case(op, stop_time: float = 3.0, output_interval: float = 1e-4,
               from_equilibrium: bool | None = None, name: str | None = None) -> HistoryCase:
    """A constant operating point (harness.operating_point.OperatingPoint, which carries the
    brake and its FMU settings) from rest or eq. 9: from_equilibrium None takes the point's
    start_at_equilibrium setting (default false: from rest)."""
    _check_span(stop_time, output_interval)
    if from_equilibrium is None:
        from_equilibrium = bool(op.settings.get("start_at_equilibrium", False))
    sv = op.start_values(from_equilibrium=from_equilibrium)
    name = name or f"F{op.F:g}N_{op.rpm:g}rpm" + ("_eq" if from_equilibrium else "")
    title = f"{op.label()}, from " + ("equilibrium" if from_equilibrium else "rest")
    return HistoryCase(name, title, sv, None, stop_time, output_interval, op.F, op.rpm,
                       parameters=op.parameters)


def operating_point_case(p: Parameters, F: float | None = None, pressure_mpa: float | None = None,
                         rpm: float | None = None, stop_time: float = 3.0,
                         output_interval: float = 1e-4, from_equilibrium: bool | None = None,
                         settings: Mapping[str, float] | None = None,
                         name: str | None = None) -> HistoryCase:
    """A constant operating point of brake p from clamp force F [N] or pressure [MPa] and
    rpm; settings: FMU settings (max_step, start_at_equilibrium)."""
    from harness.operating_point import OperatingPoint

    op = OperatingPoint.of(F=F, pressure_mpa=pressure_mpa, rpm=rpm, overrides=settings,
                           parameters=p)
    return point_case(op, stop_time, output_interval, from_equilibrium, name)


def read_inputs(path: Path) -> np.ndarray:
    """Input signals from a CSV: time, brake_pressure, disc_speed, in SI unless the header
    gives a unit (``brake_pressure[MPa]``, ``disc_speed[rpm]``; harness.units)."""
    from harness.units import read_signal_csv

    return read_signal_csv(path, INPUT_COLUMNS)


def inputs_case(path: Path, p: Parameters, stop_time: float | None = None,
                output_interval: float = 1e-4, from_equilibrium: bool | None = None,
                settings: Mapping[str, float] | None = None,
                name: str | None = None) -> HistoryCase:
    """Time-varying inputs from a CSV (read_inputs), held by fmpy between its rows, on brake p
    (from_equilibrium None: the settings' start_at_equilibrium, default false)."""
    from harness.operating_point import parameter_start_values, split_overrides

    data = read_inputs(path)
    stop = float(data["time"][-1]) if stop_time is None else stop_time
    _check_span(stop, output_interval)
    physics_, settings_ = split_overrides(settings)
    if physics_:
        raise ValueError("inputs_case: physics parameters belong in p, not in settings")
    if from_equilibrium is None:
        from_equilibrium = bool(settings_.get("start_at_equilibrium", False))
    sv = parameter_start_values(p)
    sv.update(settings_)
    sv.update({"brake_pressure": float(data["brake_pressure"][0]),
               "disc_speed": float(data["disc_speed"][0]),
               "start_at_equilibrium": bool(from_equilibrium)})
    return HistoryCase(name or Path(path).stem, f"inputs from {Path(path).name}", sv, data, stop,
                       output_interval, parameters=p)


def paper_cases(p: Parameters, output_interval: float = 1e-4, stop_time: float | None = None,
                settings: Mapping[str, float] | None = None):
    """The paper's three operating points (harness.paper.PAPER_CASES) as history cases on
    brake p. With another brake than the paper's, the cases are named after the operating
    point (F1000N_150rpm), not paper_..., so that a folder named paper_ holds the paper's brake."""
    from harness.operating_point import OperatingPoint

    return [point_case(OperatingPoint.of(F=c.F, rpm=c.rpm, overrides=settings, parameters=p),
                       stop_time or c.stop_time, output_interval, name=paper_case_name(c, p, settings))
            for c in PAPER_CASES]


def paper_case_name(case, p: Parameters, settings: Mapping | None = None) -> str:
    """The name of one of the paper's cases (harness.paper.PAPER_CASES) run on brake p:
    its own (paper_150rpm_1000N) on the paper's brake, else the operating point's
    (F1000N_150rpm); "_eq" when it starts at the sliding equilibrium."""
    eq = "_eq" if dict(settings or {}).get("start_at_equilibrium") else ""
    return (case.name if p == PAPER else f"F{case.F:g}N_{case.rpm:g}rpm") + eq


def _check_span(stop_time, output_interval):
    if not (math.isfinite(stop_time) and stop_time > 0):
        raise UsageError(f"stop time must be > 0, got {stop_time!r}")
    if not (math.isfinite(output_interval) and 0 < output_interval <= stop_time):
        raise UsageError(f"output interval must be in (0, stop time], got {output_interval!r}")


# --------------------------------------------------------------------------- running

def run_history(runner, case: HistoryCase, **run_options) -> np.ndarray:
    """Run one case on an FMURunner; return fmpy's structured result.

    run_options go to FMURunner.run (max_rows, progress)."""
    return runner.run(case.start_values, stop_time=case.stop_time,
                      output_interval=case.output_interval, input_signals=case.inputs,
                      outputs=list(CSV_OUTPUTS), **run_options)


def final_window_start(t: np.ndarray) -> float:
    """Start [s] of the window the summary and the spectrum use: the last 0.5 s (or quarter)."""
    return float(t[-1] - min(0.5, 0.25 * t[-1]))


def linear_mode(case: HistoryCase):
    """linear.Spectrum at the case's constant operating point, or None for time-varying inputs."""
    if case.inputs is not None or case.F is None or case.rpm is None:
        return None
    return linear.spectrum(case.F, case.rpm, case.parameters)


def dominant_frequency(t: np.ndarray, a: np.ndarray):
    """metrics.dominant_frequency of an acceleration [Hz], or None when its RMS about the
    mean is below FREQUENCY_FLOOR (no vibration to speak of)."""
    a = np.asarray(a, dtype=float)
    if a.size == 0 or metrics.rms(a - a.mean()) < FREQUENCY_FLOOR:
        return None
    return metrics.dominant_frequency(t, a)


def summarize(case: HistoryCase, res: np.ndarray) -> dict:
    """What summary.json holds: per plotted DOF the final-window RMS acceleration, dominant
    frequency (None without vibration: FREQUENCY_FLOOR) and final state; the equilibrium and
    linearization at a constant operating point; the final share of stuck samples."""
    t = res["time"]
    late0 = final_window_start(t)
    out = {"name": case.name, "title": case.title, "stop_time": case.stop_time,
           "output_interval": case.output_interval, "F_N": case.F, "rpm": case.rpm,
           "start_values": case.start_values, "signals": {}}
    for q in PLOTTED:
        a = res[f"a_{q}"]
        lt, la = metrics.window(t, t, late0), metrics.window(t, a, late0)
        out["signals"][q] = {"rms_accel_final": metrics.rms(la),
                             "dominant_frequency_Hz": dominant_frequency(lt, la),
                             "final_displacement": float(res[q][-1]),
                             "final_velocity": float(res[f"v_{q}"][-1])}
    eq = case.equilibrium()
    if eq is not None:
        out["equilibrium"] = {q: eq[i] for i, q in enumerate(physics.COORDINATES)}
    mode = linear_mode(case)
    if mode is not None:
        out["linearization"] = {"n_unstable": mode.n_unstable, "growth_rate_1_s": mode.growth_rate,
                                "frequency_Hz": mode.frequency}
    out["stuck_fraction_final"] = float(np.mean(metrics.window(t, res["stuck1"], late0)))
    return out


def result_units() -> dict:
    """SI unit of every column a history's result.csv can hold (the FMU's variable table)."""
    from discbrake7dof import interface

    out = {"time": "s", **{n: spec[0] for n, spec in interface.OUTPUTS.items()},
           **{n: spec[0] for n, spec in interface.INPUTS.items()}}
    out.update({n: "1" for n in interface.INTEGER_OUTPUTS})
    return out


def write_result_csv(res: np.ndarray, path: Path) -> Path:
    """fmpy's result as a CSV whose header carries each column's SI unit, ``a_y1[m/s2]``, as
    the tool's other CSVs do (read_result_csv reads it back; any CSV reader sees the units).

    The bytes np.savetxt(fmt="%.17g", delimiter=",") writes, formatted a block of rows at a
    time (one %-format per block instead of one per row: a third less time for 30,000 rows)."""
    unit = result_units()
    header = ",".join(f"{n}[{unit[n]}]" if unit.get(n) not in (None, "", "1") else n
                      for n in res.dtype.names)
    data = np.column_stack([res[n] for n in res.dtype.names]).astype(float, copy=False)
    row = ",".join(["%.17g"] * data.shape[1]) + "\n"
    block = 4096
    with open(path, "w") as fh:
        fh.write(header + "\n")
        for i in range(0, len(data), block):
            part = data[i:i + block]
            fh.write((row * len(part)) % tuple(part.ravel().tolist()))
    return Path(path)


def read_result_csv(path: Path) -> np.ndarray:
    """A result.csv written by write_result_csv as a structured array with the plain names."""
    import re

    with open(path) as fh:
        names = [re.sub(r"\[.*\]$", "", h.strip()) for h in fh.readline().split(",")]
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    out = np.zeros(len(data), dtype=[(n, float) for n in names])
    for k, n in enumerate(names):
        out[n] = data[:, k]
    return out


#: the figures of a case: (file key, function)
FIGURES = (("accelerations", "plot_accelerations"), ("phase", "plot_phase"),
           ("spectrum", "plot_spectrum"))


def write_history(case: HistoryCase, res: np.ndarray, out_dir: Path, renderer=None,
                  interface: str = "cs") -> dict:
    """Write result.csv (units in the header), accelerations.png, phase.png, spectrum.png and
    summary.json; return the paths. renderer: a harness.presentation.render.Renderer
    that draws the figures beside this process's CSV (they are written when its wait()
    returns); None: drawn here, one after another."""
    out_dir = ensure_dir(out_dir)
    files = {"csv": out_dir / "result.csv", "accelerations": out_dir / "accelerations.png",
             "phase": out_dir / "phase.png", "spectrum": out_dir / "spectrum.png",
             "summary": out_dir / "summary.json"}
    if renderer is not None:
        for key, fn in FIGURES:
            renderer.submit(draw, fn, case, res, files[key],
                            label=f"{case.name}/{files[key].name}")
    write_result_csv(res, files["csv"])
    if renderer is None:
        for key, fn in FIGURES:
            globals()[fn](case, res, files[key])
    from harness.simulation.fmu import INTERFACE_NAMES

    summary = {**summarize(case, res), "interface": INTERFACE_NAMES[interface]}
    files["summary"].write_text(json.dumps(summary, indent=1) + "\n")
    return files


def draw(name: str, case: HistoryCase, res: np.ndarray, path: Path) -> None:
    """Draw the figure `name` (one of FIGURES' functions) of a case: what a renderer process
    runs (the function is looked up there, by name)."""
    globals()[name](case, res, path)


#: the history figures' resolution [dots per inch] (figures.save's default)
DPI = 110


def plot_accelerations(case: HistoryCase, res: np.ndarray, path: Path) -> None:
    """Acceleration time histories of y1, x1, y2, x2, yc (paper Figs. 4, 6, 8)."""
    plt = figures.pyplot()
    fig, axes = plt.subplots(len(PLOTTED), 1, figsize=(8, 10), sharex=True)
    # a fixed layout [in]: the tick labels and the label left, the title above
    left, right, top, bottom = 1.2, 0.15, 0.5, 0.6
    figures.fixed_layout(fig, left, right, top, bottom, hgap=0.22)
    columns = int(2 * (8 - left - right) * DPI)   # twice the axes' pixel columns
    t = res["time"]
    for ax, q in zip(axes, PLOTTED):
        ax.plot(*figures.decimate(t, res[f"a_{q}"], columns), lw=0.5, color="tab:blue")
        ax.set_ylabel(f"{q}'' [m/s²]")
        ax.grid(True, lw=0.3)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(f"Accelerations: {case.title}", y=1 - 0.12 / 10, va="top")
    figures.save(fig, path, dpi=DPI, layout=False)


def plot_phase(case: HistoryCase, res: np.ndarray, path: Path) -> None:
    """Phase plots, velocity over displacement, of y1, x1, y2, x2, yc (paper Figs. 5, 7, 9)."""
    plt = figures.pyplot()
    fig = plt.figure(figsize=(12, 7.5))
    # the five panels in a 2 x 3 grid, the sixth place left empty (an Axes there, even one
    # switched off, costs the making of its axes and ticks: the same figure 5-10 % faster)
    grid = fig.add_gridspec(2, 3)
    axes = [fig.add_subplot(grid[k // 3, k % 3]) for k in range(len(PLOTTED))]
    # a fixed layout [in]: each panel's tick labels and label left of it, the title above
    figures.fixed_layout(fig, left=0.9, right=0.15, top=0.5, bottom=0.45, wgap=0.9, hgap=0.62)
    eq = case.equilibrium()
    for ax, q in zip(axes, PLOTTED):
        ax.plot(res[q] * 1e3, res[f"v_{q}"], lw=0.4, color="tab:blue")
        ax.plot(res[q][0] * 1e3, res[f"v_{q}"][0], "o", ms=4, color="tab:green", label="start")
        if eq is not None:
            i = physics.COORDINATES.index(q)
            ax.plot(eq[i] * 1e3, 0.0, "x", ms=8, mew=2, color="tab:red", label="equilibrium (eq. 9)")
        ax.set_xlabel(f"{q} [mm]")
        ax.set_ylabel(f"{q}' [m/s]")
        ax.grid(True, lw=0.3)
    axes[0].legend(fontsize=7, loc="best")
    fig.suptitle(f"Phase plots: {case.title}", y=1 - 0.12 / 7.5, va="top")
    figures.save(fig, path, dpi=DPI, layout=False)


def final_window_psd(t: np.ndarray, x: np.ndarray, late0: float):
    """(f [Hz], PSD [(unit)^2/Hz]) of x over t >= late0: Welch, Hann, ~5 Hz resolution."""
    xs = metrics.window(t, x, late0)
    fs = 1.0 / float(np.median(np.diff(t)))
    nperseg = int(min(xs.size, 2 ** math.ceil(math.log2(fs / 5.0))))
    return welch(xs - xs.mean(), fs, nperseg)


def welch(x: np.ndarray, fs: float, nperseg: int):
    """scipy.signal.welch(x, fs=fs, nperseg=nperseg) with its defaults (periodic Hann window,
    half-overlapping segments, each segment's mean removed, one-sided density, mean of the
    segments) in numpy: (f [Hz], PSD [(unit)^2/Hz]). The figure's only use of scipy.signal,
    whose import costs a history more than the spectrum itself (tests/test_verb_speed.py
    checks it against scipy's)."""
    x = np.asarray(x, dtype=float)
    step = nperseg - nperseg // 2
    n_seg = (x.size - nperseg) // step + 1
    win = 0.5 - 0.5 * np.cos(2.0 * np.pi * np.arange(nperseg) / nperseg)
    idx = np.arange(nperseg)[None, :] + step * np.arange(n_seg)[:, None]
    seg = x[idx]
    seg = seg - seg.mean(axis=1, keepdims=True)
    spec = np.abs(np.fft.rfft(seg * win, n=nperseg, axis=1)) ** 2 / (fs * np.sum(win * win))
    if nperseg % 2:
        spec[:, 1:] *= 2.0
    else:
        spec[:, 1:-1] *= 2.0
    return np.fft.rfftfreq(nperseg, 1.0 / fs), spec.mean(axis=0)


def plot_spectrum(case: HistoryCase, res: np.ndarray, path: Path) -> None:
    """Spectrum of the squeal: PSD of y1'' and yc'' over the final window with the dominant
    frequency and the linearization's unstable mode marked, and a spectrogram of y1''."""
    plt = figures.pyplot()
    t = res["time"]
    late0 = final_window_start(t)
    fs = 1.0 / float(np.median(np.diff(t)))
    fmax = min(0.5 * fs, 1000.0)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 8))
    # a fixed layout [in]: the spectrogram's colour bar and its label right of both panels
    figures.fixed_layout(fig, left=0.9, right=1.1, top=0.68, bottom=0.6, hgap=0.8)
    for q, color in (("y1", "tab:blue"), ("yc", "tab:orange")):
        f, P = final_window_psd(t, res[f"a_{q}"], late0)
        top.semilogy(f, np.maximum(P, 1e-30), lw=0.8, color=color, label=f"{q}''")
    f_dom = dominant_frequency(metrics.window(t, t, late0),
                               metrics.window(t, res["a_y1"], late0))
    if f_dom is not None and math.isfinite(f_dom) and f_dom > 0:
        top.axvline(f_dom, color="k", lw=0.8, label=f"dominant {f_dom:.2f} Hz")
    mode = linear_mode(case)
    if mode is not None and mode.n_unstable > 0:
        top.axvline(mode.frequency, color="tab:red", ls="--", lw=1,
                    label=f"unstable mode of eq. 10-12: {mode.frequency:.2f} Hz, "
                          f"{mode.growth_rate:+.3g} 1/s")
    top.set_xlim(0, fmax)
    top.set_xlabel("frequency [Hz]")
    top.set_ylabel("PSD [(m/s²)²/Hz]")
    figures.fixed_title(top, f"{t[-1] - late0:.2g} s final window", fontsize=10)
    top.grid(True, lw=0.3, which="both")
    top.legend(fontsize=8, loc="upper right")
    a = res["a_y1"] - float(np.mean(res["a_y1"]))
    nfft = int(min(a.size // 4, 2 ** math.ceil(math.log2(fs / 10.0))))
    if not np.any(a):
        # y1'' constant throughout (a run from its equilibrium that stays there): a spectrogram
        # of nothing is log10(0) = -inf dB everywhere; say so instead of drawing it
        bottom.text(0.5, 0.5, "y1'' is constant throughout: no vibration, no spectrogram",
                    transform=bottom.transAxes, ha="center", va="center", fontsize=9)
        bottom.set_xlim(float(t[0]), float(t[-1]))
    elif nfft >= 16:
        # a segment with no power at some frequency is -inf dB (the lowest colour), not a
        # warning on stderr
        with np.errstate(divide="ignore"):
            _, _, _, im = bottom.specgram(a + 1e-30, NFFT=nfft, Fs=fs, noverlap=nfft * 3 // 4,
                                          cmap="viridis", scale="dB")
        # a colour bar beside the spectrogram, outside its axes: both panels keep one width
        cax = bottom.inset_axes([1.015, 0.0, 0.025, 1.0])
        fig.colorbar(im, cax=cax, label="PSD of y1'' [dB re 1 (m/s²)²/Hz]")
    bottom.set_ylim(0, fmax)
    bottom.set_xlabel("time [s]")
    bottom.set_ylabel("frequency [Hz]")
    figures.fixed_title(bottom, "spectrogram of y1''", fontsize=10)
    fig.suptitle(f"Spectrum: {case.title}", y=1 - 0.12 / 8, va="top")
    figures.save(fig, path, dpi=DPI, layout=False)
