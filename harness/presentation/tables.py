"""CSV tables of the stability and uncertainty analyses (one writer per table).

Stability (harness.analysis.boundary, .time_domain): grid.csv, table3_differences.csv,
boundary_*.csv, time_domain.csv. Uncertainty (harness.analysis.uncertainty):
probability.csv, critical_force.csv, confirmation.csv.

Critical forces and speeds follow harness.analysis.boundary's convention: 0 where the
count is reached at the lower end of the range, inf where it is not reached at all. A brake
with delta > 1 can be unstable in a band of speeds only (stable at vanishing speed): its
boundary_speed_vs_force.csv leaves the critical speed empty there (there is no single one)
and gives the band's edges in unstable_from_rpm_n*, unstable_to_rpm_n* (empty: no band; inf:
still unstable at boundary.RPM_MAX).
"""
from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Sequence

from typing import TYPE_CHECKING

from harness.analysis.boundary import (BoundaryCurve, StabilityGrid, Table3Comparison, critical_force,
                                      critical_forces)

if TYPE_CHECKING:  # only for the annotations: the uncertainty module brings scipy.stats
    from harness.analysis import uncertainty as unc
    from harness.analysis.time_domain import TimeDomainComparison
from harness.paths import ensure_dir


def write_csv(path, header: Sequence[str], rows) -> Path:
    """A CSV with a header row; floats written with 10 significant digits."""
    path = Path(path)
    ensure_dir(path.parent)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for row in rows:
            w.writerow([f"{x:.10g}" if isinstance(x, float) else x for x in row])
    return path


#: the user-unit columns every force x speed table carries beside F [N] and rpm
USER_UNIT_COLUMNS = ["brake_pressure[MPa]", "vehicle_speed[km/h]"]


def user_units(F: float, rpm: float, p) -> list[float]:
    """[line pressure MPa, vehicle speed km/h] of a cell (harness.units; paper's rolling radius)."""
    from harness import units

    return [units.mpa_from_pa(units.pressure_from_force(float(F), p)),
            units.kmh_from_rpm(float(rpm))]


# --------------------------------------------------------------------------- stability

def write_grid_csv(grid: StabilityGrid, path) -> Path:
    paper = grid.paper()
    rows = []
    crit = critical_forces(grid.speeds, (2,), p=grid.parameters)[2]
    for i, v in enumerate(grid.speeds):
        fc = crit[i]
        for j, f in enumerate(grid.forces):
            rows.append([float(v), float(f), *user_units(f, v, grid.parameters),
                         int(grid.n_unstable[i, j]),
                         "" if paper[i, j] < 0 else int(paper[i, j]),
                         float(grid.growth_rate[i, j]), float(grid.frequency[i, j]),
                         float(grid.damping_ratio[i, j]), fc])
    return write_csv(path, ["rpm", "F_N", *USER_UNIT_COLUMNS, "n_unstable", "paper_n_unstable",
                            "growth_rate_1_s",
                            "frequency_Hz", "damping_ratio", "critical_force_N"], rows)


def write_table3_csv(comp: Table3Comparison, path) -> Path:
    rows = [[d.rpm, d.F, d.paper, d.model, d.growth_rate, d.level, d.critical_force, d.margin]
            for d in comp.differing]
    return write_csv(path, ["rpm", "F_N", "paper_n_unstable", "model_n_unstable",
                            "growth_rate_1_s", "level", "critical_force_N", "margin"], rows)


def write_boundary_csv(curve: BoundaryCurve, path) -> Path:
    """boundary_force_vs_speed.csv or boundary_speed_vs_force.csv [N, rpm]; with the curve's
    bands (delta > 1) also each level's band of unstable speeds, and an empty cell for what
    does not exist (no single critical speed, no band)."""
    levels = sorted(curve.critical)
    if curve.variable == "rpm":
        header = ["rpm"] + [f"critical_force_N_n{k}" for k in levels]
    else:
        header = ["F_N"] + [f"critical_speed_rpm_n{k}" for k in levels]
    columns = [curve.critical[k] for k in levels]
    if curve.bands is not None:
        for k in levels:
            header += [f"unstable_from_rpm_n{k}", f"unstable_to_rpm_n{k}"]
            columns += list(curve.bands[k])
    rows = [[float(x)] + [_or_empty(float(c[i])) for c in columns]
            for i, x in enumerate(curve.values)]
    return write_csv(path, header, rows)


def _or_empty(x: float):
    """x, or "" where it is nan (a value that does not exist)."""
    return "" if math.isnan(x) else x


def write_time_domain_csv(comp: TimeDomainComparison, path) -> Path:
    rows = [[c.rpm, c.F, *user_units(c.F, c.rpm, comp.grid.parameters), c.n_unstable,
             c.growth_rate, c.eigen, c.td.verdict, c.td.td_rate,
             c.td.late_rate, c.td.stick_fraction, c.td.rms_late, c.status, c.td.error]
            for c in comp.cells]
    return write_csv(path, ["rpm", "F_N", *USER_UNIT_COLUMNS, "n_unstable", "growth_rate_1_s",
                            "eigen_verdict",
                            "time_domain_verdict", "envelope_rate_1_s", "late_envelope_rate_1_s",
                            "late_stick_fraction", "late_rms_a_y1_m_s2", "agreement", "error"], rows)


# --------------------------------------------------------------------------- uncertainty

def write_probability_csv(res: unc.MonteCarloResult, path) -> Path:
    """Per (speed, force) cell: unstable samples, P, Wilson interval, nominal and paper
    counts, the share of samples with the paper's count, the count histogram."""
    rows = []
    for i, v in enumerate(res.speeds):
        for j, F in enumerate(res.forces):
            paper = res.paper_count(i, j)
            share = res.p_matches_paper(i, j)
            rows.append([f"{v:g}", f"{F:g}", *user_units(F, v, res.samples.base), res.samples.n,
                         int(res.k_unstable[i, j]),
                         f"{res.probability[i, j]:.6g}", f"{res.lower[i, j]:.6g}",
                         f"{res.upper[i, j]:.6g}", int(res.nominal_count[i, j]),
                         "" if paper is None else paper, "" if share is None else f"{share:.6g}"]
                        + [int(res.count_hist[c, i, j]) for c in range(7)])
    return write_csv(path, ["disc_speed[rpm]", "force[N]", *USER_UNIT_COLUMNS, "samples",
                            "unstable", "P_unstable",
                            f"P_lower_{res.confidence:g}", f"P_upper_{res.confidence:g}",
                            "nominal_n_unstable", "paper_n_unstable", "P_matches_paper"]
                     + [f"samples_with_{c}_unstable" for c in range(7)], rows)


def write_critical_csv(res: unc.MonteCarloResult, sens, path) -> Path:
    """Per speed: deterministic F_crit, Monte Carlo mean/std/quantiles, first-order std and
    the sensitivities."""
    st = res.f_crit_stats()
    from harness.analysis import uncertainty as unc

    lin_sd = unc.linearized_sd(res, sens)
    rows = [[f"{v:g}", f"{res.deterministic[i]:.6f}", f"{st['mean'][i]:.6f}",
             f"{st['std'][i]:.6f}", f"{st['q05'][i]:.6f}", f"{st['q50'][i]:.6f}",
             f"{st['q95'][i]:.6f}", f"{lin_sd[i]:.6f}"]
            + [f"{s.derivative[i]:.6g}" for s in sens]
            + [f"{s.per_standard_error[i]:.6g}" for s in sens]
            for i, v in enumerate(res.speeds)]
    return write_csv(path, ["disc_speed[rpm]", "F_crit_nominal[N]", "F_crit_mc_mean[N]",
                            "F_crit_mc_std[N]", "F_crit_q05[N]", "F_crit_q50[N]", "F_crit_q95[N]",
                            "F_crit_linearized_std[N]"]
                     + [f"dFcrit_d{s.name}[{_per(s.name)}]" for s in sens]
                     + [f"dFcrit_per_se_{s.name}[N]" for s in sens], rows)


def _per(name: str) -> str:
    """Unit of dF_crit/d(name): N per the parameter's SI unit (N for a pure number)."""
    from harness.parameter_sets import unit_of

    unit = unit_of(name) or "1"
    return "N" if unit == "1" else f"N/({unit})"


#: confirmation.csv's header of each key of a confirmation row (harness.analysis.uncertainty
#: .confirm_chunk) that has a unit; the sample's parameters get theirs from the FMU's
_CONFIRMATION_HEADERS = {"F": "force[N]", "rpm": "disc_speed[rpm]",
                         "linear_growth": "linear_growth[1/s]", "td_growth": "td_growth[1/s]"}


def _confirmation_header(key: str) -> str:
    from harness.parameter_sets import unit_of
    from harness.units import header_with_unit

    if key in _CONFIRMATION_HEADERS:
        return _CONFIRMATION_HEADERS[key]
    unit = unit_of(key)
    return header_with_unit(key, None if unit in (None, "1") else unit)


def write_confirmation_csv(rows, path) -> Path:
    """The time-domain confirmation runs (harness.analysis.uncertainty.confirm), one per row:
    force[N], disc_speed[rpm], the sample's parameters (SI, unit in the header),
    linear_growth[1/s] and td_growth[1/s] (the envelope's), the verdicts and agree."""
    keys = list(rows[0].keys())
    return write_csv(path, [_confirmation_header(k) for k in keys],
                     [[r[k] for k in keys] for r in rows])
