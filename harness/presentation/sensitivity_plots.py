"""Files of ``discbrake sensitivity``: sensitivity.json, sensitivity.csv (ranked) and the
tornado figure, from harness.analysis.sensitivity.Sensitivity."""
from __future__ import annotations

import math
from pathlib import Path
from typing import Sequence

import numpy as np

from harness.analysis.sensitivity import NAMES, Sensitivity
from harness.parameter_sets import unit_of
from harness.presentation import figures
from harness.presentation.design_files import write_json
from harness.presentation.tables import write_csv


def sensitivity_json(s: Sensitivity, envelope: Sequence[Sensitivity] = ()) -> dict:
    """The sensitivity.json structure (issue 17): the point, its growth rate and critical
    values, d Re lambda/d ln p and the critical values' elasticities for every parameter."""
    data = {
        "point": {"force": s.F, "rpm": s.rpm},
        "growth_rate": s.growth_rate,
        "critical_force": _critical(s.critical_force),
        "critical_speed": _critical(s.critical_speed),
        **_reasons(s),
        "derivatives": {"growth_rate": dict(s.derivatives)},
        "elasticities": {"critical_force": dict(s.elasticities["critical_force"]),
                         "critical_speed": dict(s.elasticities["critical_speed"])},
        "critical_pressure_elasticities": dict(s.elasticities["critical_pressure"]),
        "held": s.held,
        "frequency": s.frequency,
        "parameters": s.parameters.as_dict(),
        "units": {"force": "N", "rpm": "rpm", "growth_rate": "1/s", "critical_force": "N",
                  "critical_speed": "rpm", "derivatives": "1/s per unit ln p (d Re lambda / d ln p)",
                  "elasticities": "1 (d ln X / d ln p, % per %)"},
        "note": ("first-order, analytic: d lambda = w^H dA v / (w^H v) with dA/d ln p from the "
                 "Jacobian's structure; critical values by the implicit function theorem. null: "
                 "the critical value is 0 or inf (no boundary to move) or undefined."),
    }
    if len(envelope) > 1:
        data["envelope"] = [{"force": e.F, "rpm": e.rpm, "growth_rate": e.growth_rate,
                             "critical_force": _critical(e.critical_force),
                             "critical_speed": _critical(e.critical_speed), **_reasons(e)}
                            for e in envelope]
        data["worst_over_envelope"] = {
            key: {n: _worst([_pick(e, key)[n] for e in envelope]) for n in NAMES}
            for key in ("growth_rate", "critical_force", "critical_speed")}
    return data


def _critical(x: float):
    """A critical value, or None where boundary's convention gives 0, inf or nan (no
    boundary to move: the *_reason field says why)."""
    return float(x) if math.isfinite(x) and x > 0.0 else None


def _reasons(s: Sensitivity) -> dict:
    """{"critical_force_reason": ..., "critical_speed_reason": ...} for the critical values
    that are not numbers: what is the case, in words (harness.analysis.braking)."""
    from harness.analysis.braking import critical_force_words, critical_speed_words

    out = {}
    if _critical(s.critical_force) is None:
        out["critical_force_reason"] = critical_force_words(s.critical_force)
    if _critical(s.critical_speed) is None:
        out["critical_speed_reason"] = critical_speed_words(s.critical_speed, s.F, s.parameters)
    return out


def _num(x: float, spec: str, width: int) -> str:
    """x formatted by spec, or "n/a" (right-aligned to width) where it is not finite."""
    return format(x, spec) if math.isfinite(x) else format("n/a", f">{width}")


def _pick(s: Sensitivity, key: str) -> dict:
    return s.derivatives if key == "growth_rate" else s.elasticities[key]


def _worst(values):
    """The value of largest magnitude (nan ignored; nan if all are)."""
    v = [x for x in values if math.isfinite(x)]
    return max(v, key=abs) if v else math.nan


def write_sensitivity_json(s, envelope, path) -> Path:
    return write_json(sensitivity_json(s, envelope), path)


def ranking_key(s: Sensitivity) -> str:
    """Rank by the critical load's elasticity where it exists (the critical pressure when the
    load is held as a pressure, so that A_piston ranks by its effect), else by the growth rate."""
    key = "critical_pressure" if s.held == "pressure" else "critical_force"
    return key if any(math.isfinite(v) for v in s.elasticities[key].values()) else "growth_rate"


def table_rows(s: Sensitivity) -> list:
    """[rank, name, value, unit, dRe/dlnp, e_Fcrit, e_vcrit, e_Pcrit] ranked by effect."""
    rows = []
    for k, n in enumerate(s.ranked(ranking_key(s)), 1):
        rows.append([k, n, float(getattr(s.parameters, n)), unit_of(n), s.derivatives[n],
                     s.elasticities["critical_force"][n], s.elasticities["critical_speed"][n],
                     s.elasticities["critical_pressure"][n]])
    return rows


def write_sensitivity_csv(s: Sensitivity, path) -> Path:
    return write_csv(path, ["rank", "parameter", "value[SI]", "unit", "dgrowth_rate_dlnp[1/s]",
                            "elasticity_critical_force[1]", "elasticity_critical_speed[1]",
                            "elasticity_critical_pressure[1]"], table_rows(s))


def plot_tornado(s: Sensitivity, path, n_top: int = 12) -> Path:
    """Horizontal bars per parameter, ranked by effect: d Re lambda / d ln p, and the
    elasticities of the critical force and the critical speed."""
    plt = figures.pyplot()
    key = ranking_key(s)
    names = [n for n in s.ranked(key)
             if abs(s.derivatives[n]) > 1e-12 or abs(np.nan_to_num(_pick(s, key)[n])) > 1e-12]
    names = names[:n_top][::-1]
    load = (("critical pressure: d ln P_crit / d ln p [-]", s.elasticities["critical_pressure"])
            if s.held == "pressure" else
            ("critical force: d ln F_crit / d ln p [-]", s.elasticities["critical_force"]))
    # sign of an increase that stabilizes: a lower growth rate, a higher critical load, a
    # lower critical speed; stabilizing bars blue, destabilizing red
    panels = [("growth rate: d Re λ / d ln p [1/s]", s.derivatives, -1), load + (1,),
              ("critical speed: d ln v_crit / d ln p [-]", s.elasticities["critical_speed"], -1)]
    w, h = 12.0, 0.45 * len(names) + 1.8
    fig, axes = plt.subplots(1, 3, figsize=(w, h), sharey=True)
    # a fixed layout [in] (no tight_layout: it draws the figure once more to measure it):
    # the parameter names (8 characters at most) left, the suptitle and panel titles above,
    # the tick labels and the colour note below; 0.25 in between the panels
    left, right, top, bottom, gap = 0.95, 0.15, 0.65, 0.5, 0.25
    fig.subplots_adjust(left=left / w, right=1 - right / w, top=1 - top / h, bottom=bottom / h,
                        wspace=gap / ((w - left - right - 2 * gap) / 3))
    y = np.arange(len(names))
    for ax, (title, vals, good) in zip(axes, panels):
        v = np.array([vals[n] for n in names], dtype=float)
        ok = np.isfinite(v)
        ax.barh(y[ok], v[ok], color=list(np.where(v[ok] * good > 0, "tab:blue", "tab:red")))
        ax.axvline(0, color="k", lw=0.8)
        ax.set_title(title, fontsize=9)
        ax.grid(alpha=0.3, axis="x")
        if not ok.any():
            ax.text(0.5, 0.5, "no finite boundary here", transform=ax.transAxes, ha="center")
    axes[0].set_yticks(y)
    axes[0].set_yticklabels(names)
    fig.text(0.01, 0.01, "blue: raising the parameter stabilizes; red: it destabilizes",
             fontsize=8)
    fc = (f"F_crit {s.critical_force:.4g} N" if _critical(s.critical_force) is not None
          else "no critical force")
    vc = (f"v_crit {s.critical_speed:.4g} rpm" if _critical(s.critical_speed) is not None
          else "no critical speed")
    fig.suptitle(f"Sensitivities at {s.F:g} N, {s.rpm:g} rpm (growth rate {s.growth_rate:+.3g} 1/s, "
                 f"{fc}, {vc})", fontsize=10, y=1 - 0.1 / h, va="top")
    return figures.save(fig, path, layout=False)


def summary_lines(s: Sensitivity, n_top: int = 8) -> list:
    """A ranked text table of the largest effects (console and report)."""
    from harness.analysis.braking import critical_force_words, critical_speed_words

    lines = [f"at {s.F:g} N, {s.rpm:g} rpm (load held as {s.held}): growth rate "
             f"{s.growth_rate:+.5g} 1/s at {s.frequency:.2f} Hz; "
             f"{critical_force_words(s.critical_force)}; "
             + (f"critical speed {s.critical_speed:.6g} rpm"
                if _critical(s.critical_speed) is not None
                else critical_speed_words(s.critical_speed, s.F, s.parameters)),
             f"  {'parameter':<10} {'dRe/dln p [1/s]':>16} {'e(F_crit)':>10} {'e(P_crit)':>10} "
             f"{'e(v_crit)':>10}"]
    for row in table_rows(s)[:n_top]:
        _, n, _, _, g, ef, ev, ep = row
        lines.append(f"  {n:<10} {_num(g, '>+16.5g', 16)} {_num(ef, '>+10.4f', 10)} "
                     f"{_num(ep, '>+10.4f', 10)} {_num(ev, '>+10.4f', 10)}")
    if not any(math.isfinite(v) for v in s.elasticities["critical_speed"].values()):
        lines.append("  n/a: no critical value there to move")
    return lines
