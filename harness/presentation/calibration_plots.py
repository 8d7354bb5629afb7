"""Files of the calibration verbs: friction_fit.json / friction.ssv / friction_fit.png
(fit-friction) and calibration.json / calibration.ssv / calibration.png (calibrate).

Values in the JSON files are SI, under the FMU's parameter names; a value that is not
finite (a critical force that does not exist) is written as null.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from harness import units
from harness.parameter_sets import write_ssv
from harness.presentation import figures


def _clean(obj):
    """JSON-safe: numpy scalars to float, non-finite floats to None."""
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, np.ndarray):
        return _clean(obj.tolist())
    return obj


def write_json(data: dict, path) -> Path:
    path = Path(path)
    path.write_text(json.dumps(_clean(data), indent=2, allow_nan=False) + "\n")
    return path


# --------------------------------------------------------------------------- fit-friction

def friction_record(fit) -> dict:
    """The content of friction_fit.json (see harness.analysis.friction_fit.FrictionFit)."""
    from harness.analysis.friction_fit import UNITS

    d = fit.data
    return {
        "parameters": fit.parameters,
        "std_errors": fit.std_errors,
        "units": UNITS,
        "free": fit.free,
        "fixed": fit.fixed,
        "covariance": {"names": fit.free, "matrix": fit.covariance.tolist()},
        "correlation": {"names": fit.free, "matrix": fit.correlation.tolist()},
        "condition_number": fit.condition_number,
        "warnings": fit.warnings(),
        "n_points": fit.n_points,
        "rmse": fit.rmse,
        "r2": fit.r2,
        "speed_column": d.speed_column,
        "R_E": d.R_E,
        "parameter_set": fit.parameter_set(),
        "display": {"v_s[rpm]": units.rpm_from_rad_s(fit.parameters["omega_s"]),
                    "v_s[m/s]": fit.parameters["omega_s"] * d.R_E},
        "source": d.source,
        "note": "omega_s is the Stribeck speed as a disc angular slip speed [rad/s] (the FMU's "
                "unit); the sliding speed at the effective radius is R_E * omega_s [m/s]. "
                "Standard errors and covariance: s^2 (J^T W J)^-1 with s^2 = sum(w r^2)/(n - k).",
    }


def write_friction_files(fit, out: Path) -> list:
    out = Path(out)
    files = [write_json(friction_record(fit), out / "friction_fit.json")]
    desc = (f"Stribeck fit of {fit.n_points} points ({fit.data.source or 'data'}); omega_s in rad/s "
            f"of disc slip speed (R_E = {fit.data.R_E:g} m)")
    files.append(write_ssv(fit.parameter_set(), out / "friction.ssv", name="StribeckFit",
                           description=desc))
    files.append(plot_friction_fit(fit, out / "friction_fit.png"))
    return files


def plot_friction_fit(fit, path) -> Path:
    """Data, fitted curve with its 95 % confidence band, and residuals (cf. paper Fig. 3)."""
    plt = figures.pyplot()
    d = fit.data
    if d.speed_column == "slip":
        conv, label = (lambda w: np.asarray(w) * d.R_E), "slip speed at R_E [m/s]"
    else:
        conv, label = (lambda w: np.asarray(w) / units.rad_s_from_rpm(1.0)), \
            "disc (slip) speed [rpm]"
    grid = np.linspace(0.0, float(d.speed.max()) * 1.02, 400)
    lo, hi = fit.band(grid)
    fig, (ax, axr) = plt.subplots(2, 1, figsize=(7.5, 6.5), sharex=True,
                                  gridspec_kw={"height_ratios": [3, 1.3]})
    ax.plot(conv(d.speed), d.mu, ".", ms=3, color="0.55", label=f"data ({fit.n_points} points)")
    ax.fill_between(conv(grid), lo, hi, color="tab:red", alpha=0.25, lw=0,
                    label="95 % confidence band (delta method)")
    p = fit.parameters
    ax.plot(conv(grid), fit.predict(grid), "-", color="tab:red",
            label=(f"fit: mu_c = {p['mu_c']:.5f}, delta_mu = {p['delta_mu']:.5f},\n"
                   f"v_s = {units.rpm_from_rad_s(p['omega_s']):.2f} rpm, delta = {p['delta']:.3g}"
                   + (" (fixed)" if "delta" in fit.fixed else "")))
    ax.set_ylabel("friction coefficient mu [-]")
    ax.set_title(f"Stribeck fit: R^2 = {fit.r2:.4f}, RMSE = {fit.rmse:.4g}")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    axr.axhline(0.0, color="k", lw=0.8)
    axr.plot(conv(d.speed), fit.residuals, ".", ms=3, color="tab:blue")
    axr.set_xlabel(label)
    axr.set_ylabel("residual [-]")
    axr.grid(alpha=0.3)
    return figures.save(fig, path)


# --------------------------------------------------------------------------- calibrate

def calibration_record(cal, rolling_radius: float, base_overrides: dict) -> dict:
    """The content of calibration.json (see harness.analysis.calibration.Calibration)."""
    from harness.analysis.calibration import NOTE

    rows = []
    for o, pr, vm, fm, cl in zip(cal.observations, cal.predictions, cal.verdict_matched,
                                 cal.frequency_matched, cal.closest_frequency):
        row = {}
        row.update({"line": o.line, "force[N]": pr.F, "rpm": pr.rpm,
                    "pressure[MPa]": units.mpa_from_pa(units.pressure_from_force(pr.F, cal.parameters)),
                    "critical_force[N]": pr.critical_force, "predicted_noise": pr.predicted_noise,
                    "margin": pr.margin, "growth_rate": pr.growth_rate,
                    "frequency": pr.frequency, "n_unstable": pr.n_unstable,
                    "verdict_matched": vm, "frequency_matched": fm,
                    "matched": bool(vm and (fm is None or fm))})
        row.update(dict(o.inputs))  # the input columns as written win over derived names
        if cl is not None:
            row["closest_frequency"] = cl
        rows.append(row)
    sp = cal.space
    out = {
        "parameters": cal.values,
        "free": list(sp.names),
        "bounds": {n: [float(a), float(b)] for n, a, b in zip(sp.names, sp.lower, sp.upper)},
        "base_overrides": base_overrides,
        "observations": rows,
        "matched": cal.n_matched,
        "total": len(cal.observations),
        "worst_margin": cal.worst_margin,
        "impossible": [cal.observations[i].line for i in cal.impossible],
        "conflicting": [cal.observations[i].line for i in cal.conflicting],
        "frequency_tolerance": cal.frequency_tolerance,
        "plausible": not cal.findings,
        "plausibility": [{"name": f.name, "value": f.value, "quantity": f.quantity,
                          "band": f.band, "slip": f.slip, "message": f.message()}
                         for f in cal.findings],
        "rolling_radius": rolling_radius,
        "note": NOTE,
        "units": {"margin": "(F - F_crit)/F_crit at the observation's speed", "growth_rate": "1/s",
                  "frequency": "Hz", "parameters": "SI (the FMU's units)"},
    }
    if cal.feasible is not None:
        out["feasible"] = cal.feasible
    from harness.analysis.calibration import identifiability

    out["identifiability"] = identifiability(cal)
    out["warnings"] = out["identifiability"]["warnings"]
    return out


def write_calibration_files(cal, out: Path, rolling_radius: float, base_overrides: dict) -> list:
    out = Path(out)
    files = [write_json(calibration_record(cal, rolling_radius, base_overrides),
                        out / "calibration.json")]
    # the whole calibrated brake (every parameter, and the FMU settings given), so that
    # --parameters calibration.ssv is this brake whatever build or base it is used with
    values = {**cal.parameters.as_dict(),
              **{k: v for k, v in base_overrides.items() if k not in cal.parameters.as_dict()}}
    files.append(write_ssv(values, out / "calibration.ssv", name="Calibration",
                           description=f"calibrated {', '.join(cal.space.names)}: "
                                       f"{cal.n_matched} of {len(cal.observations)} observations "
                                       "matched" + ("; NOT a plausible brake: " + "; ".join(
                                           f.message() for f in cal.findings)
                                           if cal.findings else "")))
    files.append(plot_calibration(cal, out / "calibration.png", rolling_radius))
    return files


def plot_calibration(cal, path, rolling_radius: float, n_speeds: int = 61) -> Path:
    """The stability boundary (line pressure [MPa] over vehicle speed [km/h]) of the base and
    the calibrated parameter sets, with the observations."""
    from harness.analysis.calibration import critical_force

    plt = figures.pyplot()
    obs = cal.observations
    kmh = [units.kmh_from_rpm(abs(o.rpm), rolling_radius) for o in obs]
    v_hi = max(max(kmh) * 1.4, 5.0)
    grid_kmh = np.linspace(0.0, v_hi, n_speeds)
    fig, ax = plt.subplots(figsize=(7.5, 5.0))
    p_max = 0.0
    for p, style, label in ((cal.space.base, "--", "base parameters"),
                            (cal.parameters, "-", "calibrated: " + ", ".join(
                                f"{k} = {v:.4g}" for k, v in cal.values.items()))):
        fc = np.array([critical_force(units.rpm_from_kmh(v, rolling_radius), p) for v in grid_kmh])
        mpa = np.array([units.mpa_from_pa(units.pressure_from_force(f, p)) if np.isfinite(f)
                        else np.nan for f in fc])
        ax.plot(grid_kmh, mpa, style, color="tab:red" if style == "-" else "0.5", label=label)
        p_max = max(p_max, float(np.nanmax(mpa)) if np.isfinite(mpa).any() else 0.0)
    for o, v, pr, ok in zip(obs, kmh, cal.predictions, cal.matched):
        y = units.mpa_from_pa(units.pressure_from_force(pr.F, cal.parameters))
        p_max = max(p_max, y)
        ax.plot(v, y, "^" if o.noise else "o", ms=9, mfc="tab:red" if o.noise else "none",
                mec="tab:red" if o.noise else "tab:blue", mew=1.6)
        if not ok:
            ax.plot(v, y, "x", ms=14, color="k", mew=2)
        ax.annotate(f"{pr.margin:+.3f}", (v, y), textcoords="offset points", xytext=(6, 6),
                    fontsize=8)
    ax.plot([], [], "^", mfc="tab:red", mec="tab:red", label="noise observed")
    ax.plot([], [], "o", mfc="none", mec="tab:blue", label="quiet observed")
    if not all(cal.matched):
        ax.plot([], [], "x", color="k", label="not matched")
    ax.set_xlim(0.0, v_hi)
    ax.set_ylim(0.0, 1.25 * p_max if p_max > 0 else 1.0)
    ax.set_xlabel(f"vehicle speed [km/h] (rolling radius {rolling_radius:g} m)")
    ax.set_ylabel("line pressure [MPa] (F = p A_piston)")
    ax.set_title(f"Stability boundary (unstable above): {cal.n_matched} of {len(obs)} observations "
                 "matched; labels: margin (F - F_crit)/F_crit", fontsize=9)
    ax.legend(fontsize=8, loc="upper left")
    ax.grid(alpha=0.3)
    return figures.save(fig, path)
