"""Files of ``discbrake modes``: modes.json, modes.csv, the stability diagram, the mode shape
of the least stable mode and its animation on a sketch of the four bodies.

Inputs are harness.analysis.modes.ModePoint lists; the brake (physics.Parameters) is passed
explicitly for the pressure columns (F = p A_piston).
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from harness import units
from harness.analysis.modes import DOFS, Mode, ModePoint, animation_frames
from harness.presentation import figures
from harness.presentation.design_files import write_json
from harness.presentation.tables import write_csv


def modes_json(points: Sequence[ModePoint]) -> dict:
    """The modes.json structure, exactly the keys of issue 17: per point force [N], rpm and
    all 14 eigenvalues (10 with "stuck": the linings stick at 0 rpm; real, imag [1/s], frequency [Hz], damping_ratio, unstable, shape per
    DOF with magnitude and phase_deg relative to the largest DOF). modes.csv carries the
    same numbers with the line pressure and vehicle speed, units in its headers."""
    return {"points": [
        {"force": pt.F, "rpm": pt.rpm, "stuck": bool(pt.stuck),
         "eigenvalues": [{"real": m.real, "imag": m.imag, "frequency": m.frequency,
                          "damping_ratio": m.damping_ratio, "unstable": bool(m.unstable),
                          "shape": m.shape()} for m in pt.modes]}
        for pt in points]}


def write_modes_json(points, path) -> Path:
    return write_json(modes_json(points), path)


def write_modes_csv(points: Sequence[ModePoint], p, rolling_radius: float, path) -> Path:
    header = (["force[N]", "brake_pressure[MPa]", "disc_speed[rpm]", "vehicle_speed[km/h]",
               "mode", "real[1/s]", "imag[1/s]", "frequency[Hz]", "damping_ratio[1]",
               "unstable"]
              + [h for d in DOFS for h in (f"{d}_magnitude[1]", f"{d}_phase[deg]")])
    rows = []
    for pt in points:
        lead = [pt.F, units.mpa_from_pa(units.pressure_from_force(pt.F, p)), pt.rpm,
                units.kmh_from_rpm(pt.rpm, rolling_radius)]
        for k, m in enumerate(pt.modes):
            rows.append(lead + [k, m.real, m.imag, m.frequency, m.damping_ratio, int(m.unstable)]
                        + [float(x) for mg, ph in zip(m.magnitude, m.phase_deg) for x in (mg, ph)])
    return write_csv(path, header, rows)


def swept_variable(points: Sequence[ModePoint]) -> tuple[str, np.ndarray]:
    """("force"|"rpm"|"point", values) of what changes along the points."""
    F = np.array([pt.F for pt in points])
    v = np.array([pt.rpm for pt in points])
    if len(points) > 1 and np.ptp(F) > 0 and np.ptp(v) == 0:
        return "force", F
    if len(points) > 1 and np.ptp(v) > 0 and np.ptp(F) == 0:
        return "rpm", v
    return "point", np.arange(len(points), dtype=float)


#: a DOF moving less than this share of the largest has no phase worth showing (the console's
#: table of the modes lists the DOFs above it)
PHASE_FLOOR = 0.05


def plot_stability_diagram(points: Sequence[ModePoint], path, p) -> Path:
    """Frequency [Hz] against real part [1/s] of every eigenvalue with Im >= 0 along the
    sweep (the stability diagram of CEA tools), coloured by the swept variable."""
    plt = figures.pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 5.0))
    what, values = swept_variable(points)
    # a fixed layout [in]: the colour bar (when there is one) takes its share of the axes'
    # width, its tick labels and label go in the right margin
    bar = what != "point" or len(points) > 1
    figures.fixed_layout(fig, left=0.75, right=0.7 if bar else 0.15, top=0.4, bottom=0.6)
    re, fr, c, unstable = [], [], [], []
    for pt, val in zip(points, values):
        for m in pt.modes:
            if m.imag >= 0:
                re.append(m.real)
                fr.append(m.frequency)
                c.append(val)
                if m.unstable:
                    unstable.append((m.real, m.frequency))
    if bar:
        sc = ax.scatter(re, fr, c=c, s=14, cmap="viridis")
        label = {"force": "clamp force F [N]", "rpm": "disc speed [rpm]",
                 "point": "operating point (order of the sweep)"}[what]
        fig.colorbar(sc, ax=ax, label=label)
    else:
        ax.scatter(re, fr, s=18, color="tab:blue", label="eigenvalue (Im >= 0)")
    ax.axvline(0.0, color="k", lw=0.8)
    ax.axvspan(0.0, max(max(re), 0.0) * 1.05 + 1e-9, color="tab:red", alpha=0.08,
               label="unstable (Re > 0)")
    # the unstable eigenvalues marked, and named where there are few of them
    if unstable:
        ax.scatter([r for r, _ in unstable], [f for _, f in unstable], s=70, facecolors="none",
                   edgecolors="tab:red", linewidths=1.6,
                   label=f"unstable eigenvalue ({len(unstable)})")
        if len(unstable) <= 4:
            for r, f in unstable:
                ax.annotate(f"{f:.1f} Hz, Re {r:+.3g} 1/s", (r, f), xytext=(-8, 8),
                            textcoords="offset points", ha="right", fontsize=8, color="tab:red")
    ax.set_xlabel("real part [1/s]")
    ax.set_ylabel("frequency [Hz]")
    if len(points) == 1:
        title = f"Eigenvalues at {points[0].F:g} N, {points[0].rpm:g} rpm"
    else:
        title = f"Stability diagram: {len(points)} operating points"
    ax.set_title(title)
    ax.legend(loc="lower left", fontsize=8)
    ax.grid(alpha=0.3)
    return figures.save(fig, path, layout=False)


def plot_mode_shape(pt: ModePoint, path, p) -> Path:
    """Magnitude and phase per DOF of the least stable mode at point pt."""
    plt = figures.pyplot()
    m = pt.least_stable
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7.0, 5.0), sharex=True)
    # a fixed layout [in]: the two-line labels left, the title above
    figures.fixed_layout(fig, left=1.05, right=0.15, top=0.38, bottom=0.4, hgap=0.25)
    x = np.arange(len(DOFS))
    a1.bar(x, m.magnitude, color=["tab:red" if m.unstable else "tab:blue"])
    a1.set_ylabel("magnitude [-]\n(relative to largest)")
    a1.set_ylim(0, 1.1)
    # the phase as a marker per DOF that moves (a bar of height 0 would show nothing for an
    # in-phase mode), each with its value; DOFs that hardly move have no meaningful phase
    moving = m.magnitude > PHASE_FLOOR
    a2.axhline(0.0, color="k", lw=0.8)
    a2.plot(x[moving], m.phase_deg[moving], "o", ms=9, color="tab:red" if m.unstable else "tab:blue")
    for k in np.flatnonzero(moving):
        a2.annotate(f"{m.phase_deg[k]:+.0f}°", (x[k], m.phase_deg[k]), xytext=(0, 9),
                    textcoords="offset points", ha="center", fontsize=8)
    for k in np.flatnonzero(~moving):
        a2.text(x[k], 0.0, "at rest", ha="center", va="center", fontsize=7, color="0.5",
                rotation=90)
    a2.set_ylabel("phase [deg]\n(relative to largest)")
    a2.set_ylim(-200, 215)
    a2.set_yticks([-180, -90, 0, 90, 180])
    a2.set_xticks(x)
    a2.set_xticklabels(DOFS)
    for a in (a1, a2):
        a.grid(alpha=0.3, axis="y")
    state = "unstable" if m.unstable else "stable"
    a1.set_title(f"Least stable mode at {pt.F:g} N "
                 f"({units.mpa_from_pa(units.pressure_from_force(pt.F, p)):.3g} MPa), "
                 f"{pt.rpm:g} rpm: {m.frequency:.2f} Hz, Re {m.real:+.4g} 1/s ({state})",
                 fontsize=9)
    return figures.save(fig, path, layout=False)


# --------------------------------------------------------------------------- animation

#: the four bodies on the sketch: x (clamping direction) to the right, y (sliding) up;
#: (x centre, y centre, width, height) in sketch units, and the DOFs that move them
_BODIES = {
    "disc": ((0.0, 0.0, 0.16, 3.0), (None, "xd")),
    "inner lining": ((-0.3, 0.0, 0.36, 1.0), ("y1", "x1")),
    "outer lining": ((0.3, 0.0, 0.36, 1.0), ("y2", "x2")),
}
_COLORS = {"disc": "0.55", "inner lining": "tab:orange", "outer lining": "tab:orange",
           "caliper": "tab:blue"}


def _caliper_outline(xc: float, yc: float):
    """A C-shaped caliper around the linings: two jaws joined by a bridge above."""
    pts = [(-0.95, -0.8), (-0.6, -0.8), (-0.6, 1.2), (0.6, 1.2), (0.6, -0.8), (0.95, -0.8),
           (0.95, 1.55), (-0.95, 1.55)]
    return [(x + xc, y + yc) for x, y in pts]


def animate_mode(pt: ModePoint, path, n_frames: int = 24, amplitude: float = 0.25) -> Path:
    """GIF of the least stable mode of pt on a sketch of disc, linings and caliper
    (matplotlib.animation with the Pillow writer). The largest DOF moves by `amplitude`
    sketch units; every other DOF in proportion and with its phase (one period)."""
    from matplotlib import animation
    from matplotlib.patches import Polygon, Rectangle

    plt = figures.pyplot()
    m: Mode = pt.least_stable
    frames = animation_frames(m, n_frames) * amplitude
    idx = {d: k for k, d in enumerate(DOFS)}
    fig, ax = plt.subplots(figsize=(4.6, 4.6))
    ax.set_xlim(-1.5, 1.5)
    ax.set_ylim(-2.0, 2.2)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_xlabel("x: clamping direction")
    ax.set_ylabel("y: sliding direction")
    ax.set_title(f"{m.frequency:.1f} Hz, Re {m.real:+.3g} 1/s at {pt.F:g} N, {pt.rpm:g} rpm",
                 fontsize=8)
    patches = {}
    for name, ((x, y, w, h), _) in _BODIES.items():
        r = Rectangle((x - w / 2, y - h / 2), w, h, fc=_COLORS[name], ec="k", alpha=0.85)
        ax.add_patch(r)
        patches[name] = r
    cal = Polygon(_caliper_outline(0.0, 0.0), closed=True, fc=_COLORS["caliper"], ec="k",
                  alpha=0.5)
    ax.add_patch(cal)
    for name, (x, y, w, h) in ((n, b[0]) for n, b in _BODIES.items()):
        ax.add_patch(Rectangle((x - w / 2, y - h / 2), w, h, fill=False, ec="0.6", ls=":"))
    ax.text(0.0, -1.85, "disc", ha="center", fontsize=7)
    ax.text(0.0, 1.7, "caliper", ha="center", fontsize=7)

    def draw(k):
        d = frames[k]
        for name, ((x, y, w, h), (ydof, xdof)) in _BODIES.items():
            dx = d[idx[xdof]]
            dy = d[idx[ydof]] if ydof else 0.0
            patches[name].set_xy((x - w / 2 + dx, y - h / 2 + dy))
        cal.set_xy(_caliper_outline(d[idx["xc"]], d[idx["yc"]]))
        return list(patches.values()) + [cal]

    anim = animation.FuncAnimation(fig, draw, frames=n_frames, blit=False)
    path = Path(path)
    anim.save(str(path), writer=animation.PillowWriter(fps=12), dpi=70)
    plt.close(fig)
    return path


# --------------------------------------------------------------------------- mode tracking

_TRACK_LABEL = {"force": "clamp force F [N]", "rpm": "disc speed [rpm]"}


def tracking_json(tr) -> dict:
    """mode_tracking.json: every tracked mode's frequency [Hz], real part [1/s] and MAC with
    the previous point along the sweep (null where the mode is not there: a stuck point),
    the onsets of instability (with their partner and whether they are a coalescence) and
    every unstable mode at every point; null_reason says what each null means."""
    stuck = [k for k, pt in enumerate(tr.points) if pt.stuck]
    return {
        "variable": tr.variable, "unit": "N" if tr.variable == "force" else "rpm",
        "values": [float(v) for v in tr.values],
        "min_mac": tr.min_mac,
        "tracks": [{"mode": t.number, "frequency": [float(x) for x in t.frequency],
                    "real": [float(x) for x in t.real], "mac": [float(x) for x in t.mac]}
                   for t in tr.tracks],
        "onsets": [{"mode": o.track, "at": o.value, "unstable": "above" if o.above else "below",
                    "frequency": o.frequency,
                    "partner": o.partner, "gap": o.gap, "gap_at_stable_end": o.gap_before,
                    "coalescence": o.coalescence,
                    "mechanism": ("coalescence: the frequencies merge, the real parts split"
                                  if o.coalescence else
                                  "negative damping: the mode turns unstable alone, no merging "
                                  "neighbour")} for o in tr.onsets],
        "unstable": [{"point": k, "force": tr.points[k].F, "rpm": tr.points[k].rpm, "mode": n,
                      "real": m.real, "frequency": m.frequency, "damping_ratio": m.damping_ratio,
                      "dominant_dof": m.dominant_dof} for k, n, m in tr.unstable_rows()],
        "units": {"frequency": "Hz", "real": "1/s", "mac": "1", "gap": "1 (|f_i - f_j| / mean)"},
        "null_reason": {
            "frequency, real": "the mode is not there: "
                               + (f"at {len(stuck)} stuck point(s) (0 rpm: the linings stick, the "
                                  "stuck brake has other modes)" if stuck else
                                  "it appears or ends inside the sweep"),
            "mac": "the mode's first point (no previous point to match)",
            "partner, gap": "no other mode at the onset moves the mode's coordinates"},
        "stuck_points": stuck,
    }


def write_tracking_json(tr, path) -> Path:
    return write_json(tracking_json(tr), path)


def write_unstable_csv(points, p, rolling_radius: float, path, tracking=None) -> Path:
    """unstable_modes.csv: one row per unstable mode (Im >= 0 of its pair) per point of the
    sweep; `mode` is the tracked mode's number when the sweep was tracked (a sweep of one
    variable), else empty."""
    header = ["point", "force[N]", "brake_pressure[MPa]", "disc_speed[rpm]",
              "vehicle_speed[km/h]", "mode", "real[1/s]", "frequency[Hz]", "damping_ratio[1]",
              "dominant_dof"]
    if tracking is not None:
        points = tracking.points
        found = tracking.unstable_rows()
    else:
        found = [(k, "", m) for k, pt in enumerate(points) for m in pt.modes
                 if m.imag >= 0 and m.unstable]
    rows = []
    for k, n, m in found:
        pt = points[k]
        rows.append([k, pt.F, units.mpa_from_pa(units.pressure_from_force(pt.F, p)), pt.rpm,
                     units.kmh_from_rpm(pt.rpm, rolling_radius), n, m.real, m.frequency,
                     m.damping_ratio, m.dominant_dof])
    return write_csv(path, header, rows)


def plot_tracking(tr, path, p) -> Path:
    """Frequency [Hz] (top) and real part [1/s] (bottom) of every tracked mode against the
    swept variable, one colour per mode; unstable stretches drawn thick, onsets marked
    (a cross; a coalescence with a ring and a label); the frequency axis broken into the
    bands where modes are, so that close modes stay apart."""
    plt = figures.pyplot()
    x = tr.values
    freqs = [t.frequency for t in tr.tracks]
    bands = _frequency_bands(freqs)
    fig = plt.figure(figsize=(9.0, 7.5))
    grid = fig.add_gridspec(len(bands) + 1, 1, height_ratios=[1.0] * len(bands) + [1.6],
                            hspace=0.12)
    fax = [fig.add_subplot(grid[i, 0]) for i in range(len(bands))]
    rax = fig.add_subplot(grid[len(bands), 0], sharex=fax[0])
    colors = plt.get_cmap("tab10")
    for t in tr.tracks:
        c = colors(t.number % 10)
        unst = np.where(t.unstable, t.real, np.nan)
        for ax in fax:
            ax.plot(x, t.frequency, color=c, lw=1.2)
            ax.plot(x, np.where(t.unstable, t.frequency, np.nan), color=c, lw=3.5)
        rax.plot(x, t.real, color=c, lw=1.2, label=t.label())
        rax.plot(x, unst, color=c, lw=3.5)
    for o in tr.onsets:
        c = colors(o.track % 10)
        rax.plot([o.value], [0.0], "x", color=c, ms=9, mew=2)
        for ax in fax:
            ax.plot([o.value], [o.frequency], "x", color=c, ms=9, mew=2)
            if o.coalescence:
                ax.plot([o.value], [o.frequency], "o", mfc="none", mec="k", ms=14)
                ax.annotate(f"coalescence of modes {o.track} and {o.partner}",
                            (o.value, o.frequency), xytext=(6, 6), textcoords="offset points",
                            fontsize=8)
    stuck = [v for v, pt in zip(x, tr.points) if pt.stuck]
    for v in stuck:
        for ax in fax + [rax]:
            ax.axvline(v, color="0.5", lw=1, ls=":")
    if stuck:
        rax.annotate("linings stuck (0 rpm): the stuck brake,\nnot tracked",
                     (stuck[0], 0.0), xytext=(8, 12), textcoords="offset points", fontsize=7,
                     color="0.35")
    for ax, (lo, hi) in zip(fax, bands):
        ax.set_ylim(lo, hi)
        ax.grid(alpha=0.3)
        ax.tick_params(labelbottom=False)
    fax[len(fax) // 2].set_ylabel("frequency [Hz]")
    rax.axhline(0.0, color="k", lw=0.8)
    rax.set_ylabel("real part [1/s]\n(> 0: unstable)")
    rax.set_xlabel(_TRACK_LABEL.get(tr.variable, tr.variable))
    rax.grid(alpha=0.3)
    handles, labels = rax.get_legend_handles_labels()
    fig.legend(handles, labels, fontsize=8, ncol=min(len(labels), 4), loc="lower center",
               frameon=False)
    n_co = len(tr.coalescences)
    what = (f"{len(tr.onsets)} onset(s), {n_co} by coalescence" if tr.onsets
            else "no mode turns unstable")
    fixed = (f"{tr.points[0].rpm:g} rpm" if tr.variable == "force"
             else f"{tr.points[0].F:g} N")
    fax[0].set_title(f"Modes tracked by MAC (worst match {tr.min_mac:.4f}) at {fixed}: {what}; "
                     "thick: unstable, x: onset", fontsize=9)
    rows = -(-len(labels) // 4)
    fig.subplots_adjust(left=0.1, right=0.98, top=0.95, bottom=0.085 + 0.028 * rows)
    path = figures.savefig(fig, path, dpi=110)
    plt.close(fig)
    return path


def _frequency_bands(freqs, pad: float = 0.06) -> list:
    """(lo, hi) [Hz] ranges that hold every tracked frequency, merged where they are closer
    than a third of the whole span (at most three), each padded."""
    f = np.concatenate([np.asarray(a)[np.isfinite(a)] for a in freqs]) if freqs else np.zeros(1)
    f = np.sort(f)
    span = max(float(f[-1] - f[0]), 1.0)
    groups = [[f[0], f[0]]]
    for v in f[1:]:
        if v - groups[-1][1] > span / 3.0 and len(groups) < 3:
            groups.append([v, v])
        else:
            groups[-1][1] = v
    out = []
    for lo, hi in groups[::-1]:  # highest band on top
        d = max(hi - lo, 0.02 * hi, 1.0)
        out.append((lo - pad * d, hi + pad * d))
    return out
