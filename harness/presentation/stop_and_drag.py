"""Files of the stop and drag manoeuvres (harness.analysis.braking): CSVs and figures.

stop.csv (time history), stop_envelope.csv (envelope growth beside the eigenvalue growth
rate along the stop), stop.png; drag.csv (one row per drag), drag.png.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from harness.analysis import linear, metrics
from harness import units
from harness.analysis.braking import (ENVELOPE_STEP, ENVELOPE_WINDOW, STOP_OUTPUTS, DragSweep,
                                      StopResult, speed_at)
from harness.presentation import figures


def write_stop_files(stop: StopResult, outdir: Path, stem: str = "stop",
                     renderer=None) -> list[Path]:
    """CSV of the time history and of the envelope analysis, and a PNG (time history,
    envelope growth vs eigenvalue growth, spectrogram of a_y1). renderer: a
    harness.presentation.render.Renderer that draws the PNG beside the CSVs (written
    when its wait() returns); None: drawn here."""
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    res = stop.result
    t = res["time"]
    v0_rpm = units.rpm_from_kmh(stop.v0_kmh, stop.rolling_radius)
    rpm = np.array([speed_at(x, v0_rpm, stop.duration) for x in t])
    png = outdir / f"{stem}.png"
    if renderer is not None:
        renderer.submit(_plot_stop, stop, rpm, png, label=png.name)
    cols = list(STOP_OUTPUTS)
    data = np.column_stack([t, rpm] + [res[c] for c in cols])
    hist = outdir / f"{stem}.csv"
    np.savetxt(hist, data, delimiter=",", header=",".join(["time_s", "disc_speed_rpm"] + cols),
               comments="", fmt="%.10g")
    env = outdir / f"{stem}_envelope.csv"
    env_rpm = np.array([speed_at(x, v0_rpm, stop.duration) for x in stop.env_t])
    np.savetxt(env, np.column_stack([stop.env_t, env_rpm, stop.env_growth, stop.linear_growth]),
               delimiter=",", comments="", fmt="%.10g",
               header="time_s,disc_speed_rpm,envelope_growth_1_per_s,eigenvalue_growth_1_per_s")
    if renderer is None:
        _plot_stop(stop, rpm, png)
    return [hist, env, png]


def _stacked_axes(fig, ratios, gaps, left=0.9, right=1.25, top=0.6, bottom=0.55):
    """Axes stacked top to bottom in a fixed layout [in]: heights in `ratios`, gaps[k] below
    axes k; all of the same width, with room on the right for a colour bar beside any."""
    W, H = fig.get_size_inches()
    free = H - top - bottom - sum(gaps)
    heights = [free * r / sum(ratios) for r in ratios]
    axes, y = [], H - top
    for k, h in enumerate(heights):
        y -= h
        axes.append(fig.add_axes([left / W, y / H, (W - left - right) / W, h / H]))
        if k < len(gaps):
            y -= gaps[k]
    return axes


def _plot_stop(stop: StopResult, rpm: np.ndarray, png: Path):
    plt = figures.pyplot()

    res = stop.result
    t = res["time"]
    fs = 1.0 / float(np.median(np.diff(t)))
    fig = plt.figure(figsize=(9, 11))
    ax = _stacked_axes(fig, [1, 2, 1.3, 2], [0.15, 0.15, 0.45])
    for a in ax[1:]:
        a.sharex(ax[0])
    for a in ax[:3]:
        a.tick_params(labelbottom=False)
    fig.text(0.5, 1 - 0.15 / 11, f"Deceleration stop: {stop.pressure / 1e6:g} MPa (F = "
             f"{stop.clamp_force:.0f} N), {stop.v0_kmh:g} km/h to rest in {stop.duration:g} s",
             ha="center", va="top", fontsize=11)
    ax[0].plot(t, rpm, "k", label="disc speed")
    ax[0].set_ylabel("disc speed [rpm]")
    if math.isfinite(stop.critical_rpm) and stop.critical_rpm > 0:
        ax[0].axhline(stop.critical_rpm, color="C3", ls="--", lw=1,
                      label=f"eigenvalue critical speed {stop.critical_rpm:.0f} rpm")
    else:  # no critical speed: say what is the case (braking.critical_speed_words)
        ax[0].plot([], [], " ", label=stop.critical_text or "no eigenvalue critical speed")
    onset = math.isfinite(stop.onset_time)
    for a in ax:
        if onset:
            a.axvline(stop.onset_time, color="C2", lw=1,
                      label=f"onset of growth (FMU envelope), t = {stop.onset_time:.3f} s, "
                            f"{stop.onset_rpm:.0f} rpm" if a is ax[0] else None)
    if not onset:
        ax[0].plot([], [], " ", label="no onset of growth within the stop")
    ax[0].legend(loc="upper right", fontsize=8)
    ax[1].plot(t, res["a_y1"], lw=0.4, label="a_y1 (start-up transient clipped)")
    ax[1].set_ylabel("a_y1 [m/s$^2$]")
    late = t >= min(0.5, 0.5 * t[-1])
    lim = 1.2 * float(np.max(np.abs(res["a_y1"][late]))) or 1.0
    ax[1].set_ylim(-lim, lim)  # the start-up transient is clipped so the late growth shows
    c, r = metrics.envelope(t, res["a_y1"], ENVELOPE_WINDOW, ENVELOPE_STEP)
    ax[1].plot(c, r * math.sqrt(2.0), "C1", lw=1, label="sqrt(2) x 40 ms RMS (envelope)")
    ax[1].legend(loc="upper right", fontsize=8)
    ax[2].plot(stop.env_t, stop.env_growth, label="envelope growth rate (FMU)")
    ax[2].plot(stop.env_t, stop.linear_growth, "--", label="largest Re(eigenvalue)")
    ax[2].axhline(0, color="k", lw=0.5)
    ax[2].set_ylabel("growth [1/s]")
    ax[2].legend(loc="upper left", fontsize=8)
    nfft = 1024
    _, _, _, im = ax[3].specgram(res["a_y1"] - res["a_y1"].mean(), NFFT=nfft, Fs=fs,
                                 noverlap=nfft * 7 // 8, cmap="viridis", scale="dB")
    hi = im.get_clim()[1]
    im.set_clim(hi - 80.0, hi)  # 80 dB below the strongest: the late growth stays visible
    ax[3].set_ylim(0, 400)
    ax[3].set_ylabel("frequency [Hz]")
    ax[3].set_xlabel("time [s]")
    figures.fixed_title(ax[3], "spectrogram of a_y1", fontsize=10)
    W, H = fig.get_size_inches()
    pos = ax[3].get_position()
    cax = fig.add_axes([pos.x1 + 0.12 / W, pos.y0, 0.15 / W, pos.height])
    fig.colorbar(im, cax=cax, label="PSD of a_y1 [dB re 1 (m/s$^2$)$^2$/Hz]")
    figures.save(fig, png, layout=False)


def write_drag_files(sweep: DragSweep, outdir: Path, stem: str = "drag",
                     renderer=None) -> list[Path]:
    """drag.csv (one row per drag) and drag.png; renderer: as write_stop_files'."""
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    csv = outdir / f"{stem}.csv"
    rows = [(pt.rpm, pt.growth, pt.linear_growth, pt.n_unstable, pt.frequency, pt.rms_late,
             pt.stick_fraction)
            for pt in sweep.points]
    np.savetxt(csv, np.array(rows, dtype=float), delimiter=",", comments="", fmt="%.10g",
               header="disc_speed_rpm,envelope_growth_1_per_s,eigenvalue_growth_1_per_s,"
                      "n_unstable,frequency_Hz,rms_a_y1_late_m_per_s2,stick_fraction_late")
    png = outdir / f"{stem}.png"
    if renderer is not None:
        renderer.submit(_plot_drag, sweep, png, label=png.name)
    else:
        _plot_drag(sweep, png)
    return [csv, png]


def _plot_drag(sweep: DragSweep, png: Path) -> Path:
    plt = figures.pyplot()

    fig, ax = plt.subplots(figsize=(7, 4))
    r = [pt.rpm for pt in sweep.points]
    ax.plot(r, [pt.growth for pt in sweep.points], "o-", label="envelope growth rate (FMU drags)")
    fine = np.linspace(min(r), max(r), 200)
    ax.plot(fine, [linear.growth_rate(sweep.clamp_force, x, sweep.params) for x in fine], "--",
            label="largest Re(eigenvalue)")
    ax.axhline(0, color="k", lw=0.5)
    if math.isfinite(sweep.critical_rpm) and sweep.critical_rpm > 0:
        ax.axvline(sweep.critical_rpm, color="C3", lw=1, ls=":",
                   label=f"eigenvalue critical speed {sweep.critical_rpm:.1f} rpm")
    if math.isfinite(sweep.onset_rpm):
        ax.plot(sweep.onset_rpm, 0.0, "D", color="C2", ms=6,
                label=f"envelope growth changes sign, {sweep.onset_rpm:.1f} rpm")
    ax.set_xlabel("disc speed [rpm]")
    ax.set_ylabel("growth rate [1/s]")
    ax.set_title(f"Drags at {sweep.pressure / 1e6:g} MPa (F = {sweep.clamp_force:.0f} N)", fontsize=10)
    ax.legend(fontsize=8)
    return figures.save(fig, png)
