"""Files of ``discbrake countermeasure``: countermeasure.json, countermeasure.ssv and the
before/after figures (boundary curves in line pressure over disc speed, growth-rate maps),
from harness.analysis.countermeasure.Countermeasure."""
from __future__ import annotations

from pathlib import Path
from typing import Mapping, Optional

import numpy as np

from harness import units
from harness.analysis import boundary, linear
from harness.analysis.countermeasure import NORM, TORQUE_PARAMETERS, Countermeasure
from harness.paper import ROLLING_RADIUS
from harness.parameter_sets import write_ssv
from harness.presentation import figures
from harness.presentation.design_files import write_json


def countermeasure_json(cm: Countermeasure, verdicts: Mapping[int, tuple],
                        rolling_radius: float) -> dict:
    """The countermeasure.json structure (issue 17); verdicts: {point index: (before, after)}
    of the FMU's time-domain verdicts (None where the FMU was not run)."""
    env = []
    for i, pt in enumerate(cm.points):
        vb, va = verdicts.get(i, (None, None))
        env.append({"pressure_mpa": pt.pressure_mpa, "rpm": pt.rpm,
                    "margin_before": float(cm.margin_before[i]),
                    "margin_after": float(cm.margin_after[i]),
                    "fmu_before": vb, "fmu_after": va,
                    "speed_kmh": units.kmh_from_rpm(pt.rpm, rolling_radius),
                    "force_before": pt.force(cm.limits.base), "force_after": pt.force(cm.parameters),
                    "growth_rate_before": linear.growth_rate(pt.force(cm.limits.base), pt.rpm,
                                                             p=cm.limits.base),
                    "growth_rate_after": linear.growth_rate(pt.force(cm.parameters), pt.rpm,
                                                            p=cm.parameters),
                    "label": pt.label,
                    "required_margin": float(cm.required[i]) if cm.required is not None
                    else cm.margin,
                    "probability_before": _at(cm.probability_before, i),
                    "probability_after": _at(cm.probability_after, i)})
    return {"free": list(cm.limits.names), "norm": NORM, "feasible": bool(cm.feasible),
            "change": dict(cm.change),
            "parameters": {n: float(getattr(cm.parameters, n)) for n in cm.limits.names},
            "envelope": env,
            "margin": cm.margin,
            "probability": cm.robust.probability if cm.robust else None,
            "samples": cm.robust.samples if cm.robust else None,
            "norm_value": cm.norm_value, "worst_margin_after": cm.best_margin,
            "blocking": [i for i in cm.blocking],
            "limits": {n: {"relative": [float(a), float(b)],
                           "si": [float(getattr(cm.limits.base, n)) * (1 + a),
                                  float(getattr(cm.limits.base, n)) * (1 + b)]}
                       for n, a, b in zip(cm.limits.names, cm.limits.lower, cm.limits.upper)},
            "units": {"pressure_mpa": "MPa", "rpm": "rpm", "margin": "1 (F_crit/F - 1)",
                      "change": "1 (p/p0 - 1)", "parameters": "SI"},
            "torque_per_mpa": {"before": cm.torque_before, "after": cm.torque_after,
                               "change": cm.torque_change, "held": bool(cm.hold_torque),
                               "unit": "N m/MPa (2 mu_c A_piston R_E)"},
            "plausible": not cm.findings,
            "plausibility": [{"name": f.name, "value": f.value, "quantity": f.quantity,
                              "band": f.band, "slip": f.slip, "message": f.message()}
                             for f in cm.findings],
            "all_parameters": cm.parameters.as_dict()}


def _at(arr, i):
    return None if arr is None else float(arr[i])


def write_countermeasure_json(cm, verdicts, rolling_radius, path) -> Path:
    return write_json(countermeasure_json(cm, verdicts, rolling_radius), path)


def write_countermeasure_ssv(cm: Countermeasure, path) -> Path:
    """The changed brake, every physics parameter, as an SSP parameter set (for --parameters
    and build_fmu.py --parameters)."""
    what = ", ".join(f"{n} {100 * r:+.2f} %" for n, r in cm.change.items())
    state = "quiet with the margin" if cm.feasible else "best reachable, NOT quiet with the margin"
    warning = ("; NOT a plausible brake: " + "; ".join(f.message() for f in cm.findings)
               if cm.findings else "")
    return write_ssv(cm.parameters.as_dict(), path, name="countermeasure",
                     description=f"discbrake countermeasure: {what} ({state} "
                                 f"{100 * cm.margin:g} %){warning}")


def _speeds(cm: Countermeasure) -> np.ndarray:
    vmax = max(abs(pt.rpm) for pt in cm.points)
    return np.linspace(max(vmax / 200, 0.1), 2.5 * vmax, 120)


def plot_boundary(cm: Countermeasure, path, rolling_radius: float = ROLLING_RADIUS) -> Path:
    """Critical line pressure vs disc speed before and after, the margin line (P_crit/(1+m))
    and the envelope points (filled: margin met after the change)."""
    plt = figures.pyplot()
    v = _speeds(cm)
    fig, ax = plt.subplots(figsize=(7.5, 5.0))
    for p, style, name in ((cm.limits.base, "--", "before"), (cm.parameters, "-", "after")):
        Fc = boundary.force_boundary(v, levels=(2,), p=p).critical[2]
        Pc = np.array([units.mpa_from_pa(units.pressure_from_force(f, p)) for f in Fc])
        ax.plot(v, Pc, style, color="k" if name == "before" else "tab:green",
                label=f"critical pressure, {name}")
        ax.plot(v, Pc / (1 + cm.margin), style, color="0.6" if name == "before" else "tab:olive",
                lw=0.8, label=f"with the {100 * cm.margin:g} % margin, {name}")
    for i, pt in enumerate(cm.points):
        ok = cm.margin_after[i] >= cm.margin
        ax.plot(pt.rpm, pt.pressure_mpa, "o", ms=8, mfc="tab:green" if ok else "none",
                mec="tab:green" if ok else "tab:red")
    ax.plot([], [], "o", mfc="tab:green", mec="tab:green", label="envelope point, margin met after")
    ax.plot([], [], "o", mfc="none", mec="tab:red", label="envelope point, margin not met")
    ax.set_xlabel("disc speed [rpm]")
    ax.set_ylabel("line pressure [MPa]")
    figures.speed_axis_in_kmh(ax, "x", rolling_radius)
    top = max(pt.pressure_mpa for pt in cm.points)
    ax.set_ylim(0, 2.0 * top)
    ax.set_xlim(0, v[-1])
    change = ", ".join(f"{n} {100 * r:+.1f} %" for n, r in cm.change.items())
    ax.set_title(("Countermeasure: " if cm.feasible else "Best reachable (not enough): ") + change,
                 fontsize=9)
    ax.legend(fontsize=7, loc="upper left")
    ax.grid(alpha=0.3)
    return figures.save(fig, path)


def map_scale(grids, at_points) -> float:
    """The colour scale's half-range [1/s] of the growth-rate maps: wide enough for the growth
    rates at the envelope points (before and after, x 2) and at least 1 1/s, never wider
    than the maps' largest |growth rate|; the far corners of the map saturate (the colour
    bar's arrows) instead of washing out the envelope's neighbourhood."""
    full = max(float(np.abs(g).max()) for g in grids) or 1.0
    near = 2.0 * max((abs(float(x)) for x in at_points), default=0.0)
    return min(full, max(near, 1.0))


def plot_maps(cm: Countermeasure, path, n: int = 41) -> Path:
    """Growth-rate maps over line pressure x disc speed before and after, zero contour and
    the envelope points (filled: margin met after the change); fixed layout."""
    plt = figures.pyplot()
    v = _speeds(cm)[:: max(1, len(_speeds(cm)) // n)]
    P = np.linspace(0.05, 2.0, n) * max(pt.pressure for pt in cm.points)
    grids, at_points = [], []
    for p in (cm.limits.base, cm.parameters):
        forces = [units.force_from_pressure(x, p) for x in P]
        grids.append(boundary.evaluate_grid(forces, v, p=p).growth_rate)
        at_points += [linear.growth_rate(pt.force(p), pt.rpm, p=p) for pt in cm.points]
    lim = map_scale(grids, at_points)
    width, height = 10.0, 4.4
    fig = plt.figure(figsize=(width, height))
    left, right, bottom, top, between, bar = 0.75, 1.15, 0.55, 0.75, 0.25, 0.18
    w = (width - left - right - between) / 2
    h = height - bottom - top
    axes = [fig.add_axes([(left + k * (w + between)) / width, bottom / height, w / width,
                          h / height]) for k in (0, 1)]
    cax = fig.add_axes([(width - right + 0.2) / width, bottom / height, bar / width, h / height])
    change = ", ".join(f"{name} {100 * r:+.1f} %" for name, r in cm.change.items())
    fig.text(0.5, 1 - 0.1 / height, figures.wrap_title(
        f"Growth rate of the least-stable mode before and after the change ({change}); black: "
        f"the stability boundary; circles: the envelope (filled: margin "
        f"{100 * cm.margin:g} % met after)", width - 0.3, 9), ha="center", va="top", fontsize=9)
    for k, (ax, g, name) in enumerate(zip(axes, grids, ("before", "after"))):
        im = ax.pcolormesh(v, units.mpa_from_pa(1.0) * P, g.T, cmap="RdBu_r", vmin=-lim, vmax=lim,
                           shading="auto")
        ax.contour(v, units.mpa_from_pa(1.0) * P, g.T, levels=[0.0], colors="k", linewidths=1.0)
        for i, pt in enumerate(cm.points):
            met = name == "after" and cm.margin_after[i] >= cm.margin
            ax.plot(pt.rpm, pt.pressure_mpa, "o", mfc="k" if met else "none", mec="k", ms=7)
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("disc speed [rpm]")
        if k:
            ax.tick_params(labelleft=False)
        else:
            ax.set_ylabel("line pressure [MPa]")
    fig.colorbar(im, cax=cax, extend="both" if lim < max(float(np.abs(g).max()) for g in grids)
                 else "neither", label="largest real part [1/s]")
    return figures.save(fig, path, layout=False)


def summary_lines(cm: Countermeasure, verdicts: Optional[Mapping[int, tuple]] = None,
                  rolling_radius: float = ROLLING_RADIUS) -> list:
    verdicts = verdicts or {}
    lines = []
    if cm.feasible:
        lines.append(f"smallest change ({NORM}: {cm.norm_value:.4g}) for a margin of "
                     f"{100 * cm.margin:g} % at every envelope point:")
    elif cm.robust is not None and cm.best_margin >= cm.margin:
        lines.append(f"NO change inside the limits gives P(unstable) <= "
                     f"{100 * cm.robust.probability:g} % at every point; the closest:")
    else:
        lines.append(f"NO change inside the limits gives a margin of {100 * cm.margin:g} % at every "
                     f"point; best reachable worst margin {100 * cm.best_margin:+.2f} % with:")
    if cm.robust is not None:
        lines.append(f"  (with P(unstable) <= {100 * cm.robust.probability:g} % at every point: "
                     f"{cm.robust.samples} Monte Carlo samples of the Stribeck fit, seed "
                     f"{cm.robust.seed}; required margins "
                     + ", ".join(f"{100 * x:.2f} %" for x in cm.required) + ")")
    for n, r in cm.change.items():
        b = float(getattr(cm.limits.base, n))
        lines.append(f"  {n}: {b:.6g} -> {b * (1 + r):.6g} ({100 * r:+.2f} %)")
    if any(n in TORQUE_PARAMETERS for n in cm.change) or cm.hold_torque:
        lines.append(f"  brake torque per MPa (2 mu_c A_piston R_E): {cm.torque_before:.4g} -> "
                     f"{cm.torque_after:.4g} N m/MPa ({100 * cm.torque_change:+.2f} %"
                     + (", held)" if cm.hold_torque else "; --hold-torque keeps it)"))
    for f in cm.findings:
        lines.append(f"warning: the changed brake is not plausible: {f.message()}")
    lines.append("envelope: margin F_crit/F - 1 before -> after; FMU verdict before -> after")
    for i, pt in enumerate(cm.points):
        vb, va = verdicts.get(i, (None, None))
        fmu = f"; FMU {vb} -> {va}" if vb is not None else ""
        if cm.probability_after is not None:
            fmu += (f"; P(unstable) {100 * cm.probability_before[i]:.1f} % -> "
                    f"{100 * cm.probability_after[i]:.1f} %")
        flag = "  BLOCKS" if i in cm.blocking else ""
        lines.append(f"  {pt.describe(rolling_radius)}: {100 * cm.margin_before[i]:+.2f} % -> "
                     f"{100 * cm.margin_after[i]:+.2f} %{fmu}{flag}")
    return lines
