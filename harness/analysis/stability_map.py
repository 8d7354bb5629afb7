"""Stability maps of the linearized model, the paper's Table 3, and their time-domain check.

Everything here is a plain function a user can call from Python; the ``stability``
verb (harness/commands/stability.py) is a thin layer over it.

* ``evaluate_grid``: eigenvalues of the 14x14 Jacobian (harness.analysis.linear, numpy) for
  every (clamp force, disc speed) cell: unstable count, growth rate, frequency and
  damping ratio of the least-stable mode.
* ``compare_table3``: the model beside the paper's Table 3 (stored once, here, as
  ``PAPER_TABLE3``): the agreement count and, for every differing cell, the model's
  critical force at that speed for the count in question.
* ``critical_force`` / ``critical_speed`` and the curves built from them: the
  stability boundary by root finding (scipy brentq) on the real parts.
* ``time_domain_sweep``: every cell run through the FMU for 3 s from rest, the a_y1
  envelope classified, and compared with the eigenvalue verdict.
* CSV and PNG writers (matplotlib, Agg backend).

Units: clamp force F in N, disc speed in rpm, growth rates in 1/s, frequencies in Hz.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, List, Optional, Sequence

import numpy as np
from scipy.optimize import brentq

from discbrake7dof.physics import DEFAULT, RPM, Parameters

from harness.presentation import figures
from harness.analysis import linear
from harness.paths import ensure_dir
from harness.errors import UsageError

# --------------------------------------------------------------------------- the paper's Table 3

#: clamp forces F [N] of the paper's Table 3 (columns)
PAPER_FORCES = (300.0, 400.0, 500.0, 600.0, 700.0, 800.0, 1000.0, 1200.0, 1500.0)
#: disc speeds v0 [rpm] of the paper's Table 3 (rows)
PAPER_SPEEDS = (15.0, 25.0, 42.0, 83.0, 100.0, 150.0, 200.0, 250.0)
#: Table 3 of Hu & Liu (2017): eigenvalues with positive real part, rows PAPER_SPEEDS,
#: columns PAPER_FORCES (transcribed from the paper; the only stored result in the project)
PAPER_TABLE3 = (
    (0, 0, 2, 2, 4, 4, 6, 6, 6),   # 15 rpm
    (0, 0, 2, 2, 2, 4, 6, 6, 6),   # 25 rpm
    (0, 0, 0, 2, 4, 4, 6, 6, 6),   # 42 rpm
    (0, 0, 0, 0, 2, 2, 4, 4, 6),   # 83 rpm
    (0, 0, 0, 0, 0, 2, 4, 4, 6),   # 100 rpm
    (0, 0, 0, 0, 0, 0, 2, 4, 4),   # 150 rpm
    (0, 0, 0, 0, 0, 0, 2, 2, 4),   # 200 rpm
    (0, 0, 0, 0, 0, 0, 0, 2, 2),   # 250 rpm
)

#: rolling radius [m] implied by the paper's 25 rpm = 3 km/h (SAE J2521 drag speeds)
ROLLING_RADIUS = 0.318


def paper_count(F: float, rpm: float) -> Optional[int]:
    """The paper's Table 3 entry at (F [N], rpm), or None if the cell is not in the table."""
    for i, v in enumerate(PAPER_SPEEDS):
        if math.isclose(v, rpm, rel_tol=0, abs_tol=1e-9):
            for j, f in enumerate(PAPER_FORCES):
                if math.isclose(f, F, rel_tol=0, abs_tol=1e-9):
                    return PAPER_TABLE3[i][j]
    return None


# --------------------------------------------------------------------------- unit conversions

def forces_from_pressures(pressures_mpa: Sequence[float], p: Parameters = DEFAULT) -> List[float]:
    """Clamp forces [N] from line pressures [MPa]: F = p * A_piston."""
    return [float(x) * 1e6 * p.A_piston for x in pressures_mpa]


def rpm_from_kmh(speeds_kmh: Sequence[float], rolling_radius: float = ROLLING_RADIUS) -> List[float]:
    """Disc speeds [rpm] from vehicle speeds [km/h] for a tyre rolling radius [m]."""
    if not (rolling_radius > 0 and math.isfinite(rolling_radius)):
        raise UsageError(f"rolling radius must be a finite number > 0 m, got {rolling_radius!r}")
    return [float(v) / 3.6 / rolling_radius / RPM for v in speeds_kmh]


def check_grid(forces: Sequence[float], speeds: Sequence[float]):
    """Validate a grid: non-empty, finite, forces >= 0 N, speeds >= 0 rpm (raise ValueError)."""
    for name, values, unit in (("force", forces, "N"), ("speed", speeds, "rpm")):
        if len(values) == 0:
            raise UsageError(f"the {name} list is empty: give at least one {name}")
        for v in values:
            if not isinstance(v, (int, float)) or not math.isfinite(v):
                raise UsageError(f"{name} {v!r} is not a finite number")
            if v < 0:
                raise UsageError(f"{name} {v!r} {unit} is negative: {name}s must be >= 0")


# --------------------------------------------------------------------------- grid evaluation

@dataclass
class StabilityGrid:
    """Eigenvalue summary on a grid; arrays are indexed [speed, force]."""

    forces: np.ndarray
    speeds: np.ndarray
    n_unstable: np.ndarray
    growth_rate: np.ndarray
    frequency: np.ndarray
    damping_ratio: np.ndarray
    parameters: Parameters = DEFAULT

    def paper(self) -> np.ndarray:
        """The paper's counts on this grid (-1 where the cell is not in Table 3)."""
        out = np.full(self.n_unstable.shape, -1, dtype=int)
        for i, v in enumerate(self.speeds):
            for j, f in enumerate(self.forces):
                c = paper_count(f, v)
                out[i, j] = -1 if c is None else c
        return out


def evaluate_grid(forces: Sequence[float] = PAPER_FORCES, speeds: Sequence[float] = PAPER_SPEEDS,
                  p: Parameters = DEFAULT) -> StabilityGrid:
    """Eigenvalue summary (harness.analysis.linear.spectrum) for every (force [N], speed [rpm]) cell."""
    forces = [float(f) for f in forces]
    speeds = [float(v) for v in speeds]
    check_grid(forces, speeds)
    shape = (len(speeds), len(forces))
    n = np.zeros(shape, dtype=int)
    g, fr, dr = np.zeros(shape), np.zeros(shape), np.zeros(shape)
    for i, v in enumerate(speeds):
        for j, f in enumerate(forces):
            s = linear.spectrum(f, v, p)
            n[i, j], g[i, j], fr[i, j], dr[i, j] = s.n_unstable, s.growth_rate, s.frequency, s.damping_ratio
    return StabilityGrid(np.array(forces), np.array(speeds), n, g, fr, dr, p)


# --------------------------------------------------------------------------- boundary

def ordered_real_part(F: float, rpm: float, level: int = 2, p: Parameters = DEFAULT) -> float:
    """The level-th largest real part [1/s]: n_unstable >= level exactly when it is > 0.

    level 2 gives the growth rate's boundary (0 -> 2 unstable), 4 and 6 the next ones.
    """
    re = np.sort(linear.eigenvalues(F, rpm * RPM, p).real)[::-1]
    return float(re[level - 1])


def critical_force(rpm: float, level: int = 2, p: Parameters = DEFAULT,
                   F_max: float = 1e5) -> float:
    """Smallest clamp force [N] at which n_unstable reaches `level` at disc speed rpm.

    Root of the level-th largest real part in F by brentq on [0, F_max]; nan if the
    count is already reached at F = 0 or not reached by F_max.
    """
    f = lambda F: ordered_real_part(F, rpm, level, p)
    lo, hi = f(0.0), f(F_max)
    if not (lo < 0.0 < hi):
        return float("nan")
    return float(brentq(f, 0.0, F_max, xtol=1e-9, rtol=1e-13, maxiter=200))


def critical_speed(F: float, level: int = 2, p: Parameters = DEFAULT,
                   rpm_max: float = 1e4) -> float:
    """Disc speed [rpm] below which n_unstable >= level at clamp force F [N].

    Root of the level-th largest real part in rpm by brentq on [0, rpm_max] (at 0
    the limit of the sliding linearization); nan if the count is not reached even at
    vanishing speed, or still reached at rpm_max.
    """
    f = lambda v: ordered_real_part(F, v, level, p)
    lo, hi = f(0.0), f(rpm_max)
    if not (lo > 0.0 > hi):
        return float("nan")
    return float(brentq(f, 0.0, rpm_max, xtol=1e-9, rtol=1e-13, maxiter=200))


@dataclass
class BoundaryCurve:
    """Critical values along a swept variable, one column per unstable count level."""

    variable: str            # "rpm" (critical force vs speed) or "F" (critical speed vs force)
    values: np.ndarray
    critical: Dict[int, np.ndarray]


def force_boundary(speeds: Sequence[float], levels=(2, 4, 6), p: Parameters = DEFAULT) -> BoundaryCurve:
    """Critical clamp force [N] vs disc speed [rpm] for each count level."""
    v = np.asarray(speeds, dtype=float)
    return BoundaryCurve("rpm", v, {k: np.array([critical_force(x, k, p) for x in v]) for k in levels})


def speed_boundary(forces: Sequence[float], levels=(2, 4, 6), p: Parameters = DEFAULT) -> BoundaryCurve:
    """Critical disc speed [rpm] vs clamp force [N] for each count level."""
    f = np.asarray(forces, dtype=float)
    return BoundaryCurve("F", f, {k: np.array([critical_speed(x, k, p) for x in f]) for k in levels})


# --------------------------------------------------------------------------- Table 3 comparison

@dataclass
class CellDifference:
    """A Table 3 cell where the model's count differs from the paper's."""

    rpm: float
    F: float
    paper: int
    model: int
    growth_rate: float
    level: int                 # the count whose threshold separates paper and model: max of both
    critical_force: float      # model's force [N] at this speed where n_unstable reaches `level`
    margin: float              # (F - critical_force) / critical_force: how borderline the cell is


@dataclass
class Table3Comparison:
    grid: StabilityGrid
    agree: int
    total: int
    differing: List[CellDifference]


def compare_table3(p: Parameters = DEFAULT) -> Table3Comparison:
    """The model's unstable counts on the paper's grid beside Table 3."""
    grid = evaluate_grid(PAPER_FORCES, PAPER_SPEEDS, p)
    paper = np.array(PAPER_TABLE3)
    diffs = []
    for i, v in enumerate(PAPER_SPEEDS):
        for j, f in enumerate(PAPER_FORCES):
            a, b = int(paper[i, j]), int(grid.n_unstable[i, j])
            if a != b:
                level = max(a, b)
                fc = critical_force(v, level, p)
                diffs.append(CellDifference(v, f, a, b, float(grid.growth_rate[i, j]), level, fc,
                                            (f - fc) / fc if math.isfinite(fc) else float("nan")))
    return Table3Comparison(grid, int(np.sum(paper == grid.n_unstable)), paper.size, diffs)


def describe_difference(d: CellDifference) -> str:
    side = "above" if d.F > d.critical_force else "below"
    return (f"{d.rpm:g} rpm, {d.F:g} N: paper {d.paper}, model {d.model} "
            f"(growth rate {d.growth_rate:+.4g} 1/s); the model reaches {d.level} unstable at "
            f"{d.critical_force:.1f} N, the cell is {abs(d.margin) * 100:.1f} % {side} it")


# --------------------------------------------------------------------------- time domain

#: observation window of the envelope fit [s]: after the step transient of the fast modes
FIT_WINDOW = (0.5, 3.0)
#: a mode counts as showing within the run when its amplitude changes by at least this
#: factor over FIT_WINDOW. The fitted envelope rate itself is precise (in the linear regime
#: it matches the eigenvalue growth rate to about 0.003 1/s), but a verdict should be visible
#: in the signal, not only in a fitted slope, and near the boundary the nonlinearity can take
#: over first: at low disc speed the step load makes the linings stick from the start
#: (15 rpm, 500 N: g = +0.25 1/s, first stick at 0.4 ms, a saturated stick-slip cycle whose
#: RMS grows only from 60 to 65 m/s2 over 3 s), so a weakly unstable cell need not grow
#: exponentially within the run.
ENVELOPE_FACTOR = 2.0
#: |eigenvalue growth rate| [1/s] below which a cell is "marginal": exp(|g| * 2.5 s) < 2,
#: i.e. |g| < ln 2 / 2.5 s = 0.277 1/s
MARGINAL_RATE = math.log(ENVELOPE_FACTOR) / (FIT_WINDOW[1] - FIT_WINDOW[0])
#: envelope rate [1/s] the time-domain classifier needs for "growing" / "decaying": half of
#: MARGINAL_RATE (a factor sqrt 2 over the window), so that a decided cell just outside the
#: marginal band is not thrown back into it by a slightly lower measured rate
TD_RATE = 0.5 * MARGINAL_RATE
#: last part of the run [s] examined for stick phases (a stick-slip limit cycle)
LATE_WINDOW = 0.5

VERDICTS_TD = ("decaying", "growing", "limit cycle", "marginal")


def eigen_verdict(growth_rate: float, marginal_rate: float = MARGINAL_RATE) -> str:
    """'unstable', 'stable' or 'marginal' (|growth rate| too small to show within 3 s)."""
    if growth_rate > marginal_rate:
        return "unstable"
    if growth_rate < -marginal_rate:
        return "stable"
    return "marginal"


def envelope_rate(t: np.ndarray, x: np.ndarray, t0: float, t1: float, width: float = 0.05) -> float:
    """Growth rate [1/s] of the envelope: least-squares slope of log RMS in windows of `width` s."""
    from harness.analysis.metrics import log_rms_slope

    return log_rms_slope(t, x, np.arange(t0, t1 + 1e-12, width))


def classify(t: np.ndarray, a: np.ndarray, stuck: np.ndarray, rate_threshold: float = TD_RATE) -> dict:
    """Classify a run from rest by its acceleration envelope (a: a_y1, stuck: 0/1 flags).

    limit cycle: a lining sticks in the last LATE_WINDOW s and the envelope over the
      last second no longer decays faster than rate_threshold (stick-slip saturation)
    growing:     envelope rate over FIT_WINDOW > rate_threshold
    decaying:    envelope rate over FIT_WINDOW < -rate_threshold
    marginal:    otherwise (the envelope changes by less than sqrt(ENVELOPE_FACTOR))
    """
    t = np.asarray(t, dtype=float)
    a = np.asarray(a, dtype=float)
    t_end = float(t[-1])
    rate = envelope_rate(t, a, FIT_WINDOW[0], min(FIT_WINDOW[1], t_end))
    late_rate = envelope_rate(t, a, max(t_end - 1.0, FIT_WINDOW[0]), t_end)
    late = t >= t_end - LATE_WINDOW
    stick_fraction = float(np.mean(np.asarray(stuck)[late] > 0)) if np.any(late) else 0.0
    if stick_fraction > 0 and late_rate > -rate_threshold:
        verdict = "limit cycle"
    elif rate > rate_threshold:
        verdict = "growing"
    elif rate < -rate_threshold:
        verdict = "decaying"
    else:
        verdict = "marginal"
    return {"verdict": verdict, "td_rate": rate, "late_rate": late_rate,
            "stick_fraction": stick_fraction}


def agreement(eigen: str, td: str) -> str:
    """'agree', 'disagree' or 'marginal' (the eigenvalue growth rate cannot show in 3 s)."""
    if eigen == "marginal":
        return "marginal"
    if eigen == "unstable":
        return "agree" if td in ("growing", "limit cycle") else "disagree"
    return "agree" if td == "decaying" else "disagree"


@dataclass(frozen=True)
class TimeDomainTask:
    """One FMU run from rest: clamp force F [N], disc speed [rpm]."""

    fmu_path: str
    F: float
    rpm: float
    stop_time: float = 3.0
    output_interval: float = 1e-3
    parameters: tuple = ()        # (name, value) pairs of FMU parameters to set


@dataclass
class TimeDomainResult:
    F: float
    rpm: float
    verdict: str
    td_rate: float
    late_rate: float
    stick_fraction: float
    rms_late: float
    error: str = ""


def run_time_domain_chunk(tasks: List[TimeDomainTask]) -> List[TimeDomainResult]:
    """Worker function for harness.simulation.engine.map_chunks: one FMU instance for the whole chunk."""
    from harness.simulation.fmu import FMURunError, FMURunner, operating_point_start_values

    out = []
    if not tasks:
        return out
    with FMURunner(tasks[0].fmu_path) as runner:
        for task in tasks:
            if task.fmu_path != str(runner.path):
                raise UsageError("all tasks of a chunk must use the same FMU")
            pars = dict(task.parameters)
            start = dict(pars)
            start.update(operating_point_start_values(
                F=task.F, rpm=task.rpm, A_piston=pars.get("A_piston", DEFAULT.A_piston)))
            try:
                res = runner.run(start, stop_time=task.stop_time,
                                 output_interval=task.output_interval,
                                 outputs=["a_y1", "stuck1", "stuck2"])
            except FMURunError as exc:
                out.append(TimeDomainResult(task.F, task.rpm, "failed", float("nan"), float("nan"),
                                            float("nan"), float("nan"), str(exc)))
                continue
            t, a = res["time"], res["a_y1"]
            stuck = np.maximum(res["stuck1"], res["stuck2"])
            c = classify(t, a, stuck)
            late = t >= t[-1] - LATE_WINDOW
            out.append(TimeDomainResult(task.F, task.rpm, c["verdict"], c["td_rate"], c["late_rate"],
                                        c["stick_fraction"], float(np.sqrt(np.mean(a[late] ** 2)))))
    return out


@dataclass
class TimeDomainCell:
    rpm: float
    F: float
    n_unstable: int
    growth_rate: float
    eigen: str
    td: TimeDomainResult
    status: str


@dataclass
class TimeDomainComparison:
    grid: StabilityGrid
    cells: List[TimeDomainCell]
    output_interval: float
    stop_time: float
    marginal_rate: float = MARGINAL_RATE

    def count(self, status: str) -> int:
        return sum(1 for c in self.cells if c.status == status)

    @property
    def disagreements(self) -> List[TimeDomainCell]:
        return [c for c in self.cells if c.status == "disagree"]

    def status_array(self) -> np.ndarray:
        """Per cell [speed, force]: 1 agree, 0 marginal, -1 disagree."""
        code = {"agree": 1, "marginal": 0, "disagree": -1}
        arr = np.zeros(self.grid.n_unstable.shape, dtype=int)
        for k, c in enumerate(self.cells):
            i, j = divmod(k, len(self.grid.forces))
            arr[i, j] = code[c.status]
        return arr


def _parameter_pairs(p: Parameters) -> tuple:
    return tuple(sorted((k, float(v)) for k, v in p.as_dict().items()
                        if v != getattr(DEFAULT, k)))


def time_domain_sweep(fmu_path, forces: Sequence[float] = PAPER_FORCES,
                      speeds: Sequence[float] = PAPER_SPEEDS, p: Parameters = DEFAULT,
                      stop_time: float = 3.0, output_interval: float = 1e-3,
                      workers: Optional[int] = None, chunk_size: Optional[int] = None,
                      progress: bool = True, grid: Optional[StabilityGrid] = None,
                      scheduler=None) -> TimeDomainComparison:
    """Run every cell through the FMU from rest in parallel and compare with the eigenvalues.

    scheduler: execution engine of harness.simulation.engine.map_chunks (None: local processes;
    "serial", "dask-local:N", "tcp://host:port" or a distributed.Client).
    """
    from harness.simulation.engine import map_chunks

    grid = grid if grid is not None else evaluate_grid(forces, speeds, p)
    pars = _parameter_pairs(p)
    tasks = [TimeDomainTask(str(fmu_path), float(f), float(v), stop_time, output_interval, pars)
             for v in grid.speeds for f in grid.forces]
    results = map_chunks(run_time_domain_chunk, tasks, workers=workers, chunk_size=chunk_size,
                         progress=progress, desc="time domain", scheduler=scheduler)
    cells = []
    for k, r in enumerate(results):
        i, j = divmod(k, len(grid.forces))
        g = float(grid.growth_rate[i, j])
        ev = eigen_verdict(g)
        status = "disagree" if r.verdict == "failed" else agreement(ev, r.verdict)
        cells.append(TimeDomainCell(float(grid.speeds[i]), float(grid.forces[j]),
                                    int(grid.n_unstable[i, j]), g, ev, r, status))
    return TimeDomainComparison(grid, cells, output_interval, stop_time)


# --------------------------------------------------------------------------- writers

def _write_csv(path: Path, header: Sequence[str], rows) -> Path:
    path = Path(path)
    ensure_dir(path.parent)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for row in rows:
            w.writerow([f"{x:.10g}" if isinstance(x, float) else x for x in row])
    return path


def write_grid_csv(grid: StabilityGrid, path) -> Path:
    paper = grid.paper()
    rows = []
    for i, v in enumerate(grid.speeds):
        fc = critical_force(float(v), 2, grid.parameters)
        for j, f in enumerate(grid.forces):
            rows.append([float(v), float(f), int(grid.n_unstable[i, j]),
                         "" if paper[i, j] < 0 else int(paper[i, j]),
                         float(grid.growth_rate[i, j]), float(grid.frequency[i, j]),
                         float(grid.damping_ratio[i, j]), fc])
    return _write_csv(path, ["rpm", "F_N", "n_unstable", "paper_n_unstable", "growth_rate_1_s",
                             "frequency_Hz", "damping_ratio", "critical_force_N"], rows)


def write_table3_csv(comp: Table3Comparison, path) -> Path:
    rows = [[d.rpm, d.F, d.paper, d.model, d.growth_rate, d.level, d.critical_force, d.margin]
            for d in comp.differing]
    return _write_csv(path, ["rpm", "F_N", "paper_n_unstable", "model_n_unstable",
                             "growth_rate_1_s", "level", "critical_force_N", "margin"], rows)


def write_boundary_csv(curve: BoundaryCurve, path) -> Path:
    levels = sorted(curve.critical)
    if curve.variable == "rpm":
        header = ["rpm"] + [f"critical_force_N_n{k}" for k in levels]
    else:
        header = ["F_N"] + [f"critical_speed_rpm_n{k}" for k in levels]
    rows = [[float(x)] + [float(curve.critical[k][i]) for k in levels]
            for i, x in enumerate(curve.values)]
    return _write_csv(path, header, rows)


def write_time_domain_csv(comp: TimeDomainComparison, path) -> Path:
    rows = [[c.rpm, c.F, c.n_unstable, c.growth_rate, c.eigen, c.td.verdict, c.td.td_rate,
             c.td.late_rate, c.td.stick_fraction, c.td.rms_late, c.status, c.td.error]
            for c in comp.cells]
    return _write_csv(path, ["rpm", "F_N", "n_unstable", "growth_rate_1_s", "eigen_verdict",
                             "time_domain_verdict", "envelope_rate_1_s", "late_envelope_rate_1_s",
                             "late_stick_fraction", "late_rms_a_y1_m_s2", "agreement", "error"], rows)


def _axes_labels(ax, grid):
    ax.set_xticks(range(len(grid.forces)))
    ax.set_xticklabels([f"{f:g}" for f in grid.forces], rotation=45 if len(grid.forces) > 12 else 0)
    ax.set_yticks(range(len(grid.speeds)))
    ax.set_yticklabels([f"{v:g}" for v in grid.speeds])
    ax.set_xlabel("clamp force F [N]")
    ax.set_ylabel("disc speed v0 [rpm]")


def plot_count_map(grid: StabilityGrid, path) -> Path:
    """Heat map of unstable counts; the paper's value in brackets, differing cells outlined."""
    plt = figures.pyplot()
    from matplotlib.colors import BoundaryNorm, ListedColormap
    paper = grid.paper()
    fig, ax = plt.subplots(figsize=(1.0 + 0.75 * len(grid.forces), 1.2 + 0.5 * len(grid.speeds)))
    cmap = ListedColormap(["#f7f7f7", "#fdd49e", "#fc8d59", "#b30000"])
    im = ax.imshow(grid.n_unstable, cmap=cmap, norm=BoundaryNorm([-1, 1, 3, 5, 7], 4),
                   origin="lower", aspect="auto")
    small = len(grid.forces) * len(grid.speeds) <= 400
    for i in range(len(grid.speeds)):
        for j in range(len(grid.forces)):
            n = int(grid.n_unstable[i, j])
            if paper[i, j] >= 0:
                ax.text(j, i, f"{n}\n({paper[i, j]})", ha="center", va="center", fontsize=8)
                if paper[i, j] != n:
                    ax.add_patch(plt.Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False,
                                               edgecolor="blue", linewidth=2.5))
            elif small:
                ax.text(j, i, f"{n}", ha="center", va="center", fontsize=8)
    _axes_labels(ax, grid)
    cb = fig.colorbar(im, ax=ax, ticks=[0, 2, 4, 6])
    cb.set_label("eigenvalues with Re > 0")
    ax.set_title("Unstable eigenvalues: model (paper Table 3 in brackets, differing cells outlined)",
                 fontsize=9)
    return figures.save(fig, path, dpi=120)


def plot_growth_map(grid: StabilityGrid, path) -> Path:
    """Heat map of the growth rate (largest real part), diverging about 0."""
    plt = figures.pyplot()
    from matplotlib.colors import TwoSlopeNorm
    g = grid.growth_rate
    lo, hi = min(float(g.min()), -1e-3), max(float(g.max()), 1e-3)
    fig, ax = plt.subplots(figsize=(1.0 + 0.75 * len(grid.forces), 1.2 + 0.5 * len(grid.speeds)))
    im = ax.imshow(g, cmap="RdBu_r", norm=TwoSlopeNorm(0.0, lo, hi), origin="lower", aspect="auto")
    if g.size <= 400:
        for i in range(g.shape[0]):
            for j in range(g.shape[1]):
                ax.text(j, i, f"{g[i, j]:.2f}", ha="center", va="center", fontsize=7)
    _axes_labels(ax, grid)
    cb = fig.colorbar(im, ax=ax)
    cb.set_ticks(np.r_[np.linspace(lo, 0.0, 4), np.linspace(0.0, hi, 5)[1:]])
    cb.set_label("growth rate max Re(lambda) [1/s]")
    ax.set_title("Growth rate of the least-stable mode", fontsize=9)
    return figures.save(fig, path, dpi=120)


def plot_boundary(force_curve: BoundaryCurve, grid: Optional[StabilityGrid], path,
                  speed_curve: Optional[BoundaryCurve] = None) -> Path:
    """Critical clamp force vs disc speed (n >= 2, 4, 6), with the grid cells marked."""
    plt = figures.pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.5))
    styles = {2: "-", 4: "--", 6: ":"}
    for k in sorted(force_curve.critical):
        ax.plot(force_curve.values, force_curve.critical[k], "k" + styles.get(k, "-"),
                label=f"critical force, n_unstable >= {k}")
    if speed_curve is not None:
        ax.plot(speed_curve.critical[2], speed_curve.values, "o", ms=3, mfc="none", color="gray",
                label="critical speed vs force (n >= 2)")
    if grid is not None:
        paper = grid.paper()
        for i, v in enumerate(grid.speeds):
            for j, f in enumerate(grid.forces):
                unstable = grid.n_unstable[i, j] > 0
                ax.plot(v, f, "o" if unstable else "s", color="#b30000" if unstable else "#2166ac",
                        ms=5)
                if paper[i, j] >= 0 and paper[i, j] != grid.n_unstable[i, j]:
                    ax.plot(v, f, "o", ms=11, mfc="none", mec="blue", mew=1.5)
        ax.plot([], [], "o", color="#b30000", label="grid cell, model unstable")
        ax.plot([], [], "s", color="#2166ac", label="grid cell, model stable")
        ax.plot([], [], "o", ms=11, mfc="none", mec="blue", label="differs from paper")
    ax.set_xlabel("disc speed v0 [rpm]")
    ax.set_ylabel("clamp force F [N]")
    ax.set_title("Stability boundary of the sliding equilibrium (unstable above the curves)",
                 fontsize=9)
    ax.legend(fontsize=7, loc="upper left")
    ax.grid(alpha=0.3)
    return figures.save(fig, path, dpi=120)


def plot_agreement_map(comp: TimeDomainComparison, path) -> Path:
    """Heat map of eigenvalue vs time-domain agreement, with the time-domain verdicts."""
    plt = figures.pyplot()
    from matplotlib.colors import BoundaryNorm, ListedColormap
    grid = comp.grid
    arr = comp.status_array()
    fig, ax = plt.subplots(figsize=(1.0 + 0.85 * len(grid.forces), 1.2 + 0.55 * len(grid.speeds)))
    cmap = ListedColormap(["#d73027", "#fee08b", "#1a9850"])
    im = ax.imshow(arr, cmap=cmap, norm=BoundaryNorm([-1.5, -0.5, 0.5, 1.5], 3), origin="lower",
                   aspect="auto")
    short = {"decaying": "dec", "growing": "grow", "limit cycle": "LC", "marginal": "marg",
             "failed": "FAIL"}
    if arr.size <= 400:
        for k, c in enumerate(comp.cells):
            i, j = divmod(k, len(grid.forces))
            ax.text(j, i, f"{short.get(c.td.verdict, c.td.verdict)}\n{c.growth_rate:+.2f}",
                    ha="center", va="center", fontsize=7)
    _axes_labels(ax, grid)
    cb = fig.colorbar(im, ax=ax, ticks=[-1, 0, 1])
    cb.ax.set_yticklabels(["disagree", "marginal", "agree"])
    ax.set_title(f"FMU time domain ({comp.stop_time:g} s from rest) vs eigenvalues; "
                 f"text: verdict, growth rate [1/s]; marginal: |g| < {comp.marginal_rate:.3f} 1/s",
                 fontsize=8)
    return figures.save(fig, path, dpi=120)
