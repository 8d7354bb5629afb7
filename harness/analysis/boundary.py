"""The stability boundary of the linearization: grid evaluation, critical forces and speeds,
and the model beside the paper's Table 3.

* ``evaluate_grid``: eigenvalues of the 14x14 Jacobian (harness.analysis.linear, numpy) for
  every (clamp force, disc speed) cell: unstable count, growth rate, frequency and
  damping ratio of the least-stable mode.
* ``critical_force`` / ``critical_speed`` and the curves built from them: the boundary
  by root finding (scipy brentq) on the ordered real parts. The one convention of the
  project for the ends of the range (every CSV, plot, print and sensitivity uses it):

  - ``critical_force(rpm, level)``: the smallest clamp force at which ``level``
    eigenvalues are unstable; **0.0** if they already are at F = 0, **math.inf** if
    they are not by F_max (default 1e7 N);
  - ``critical_speed(F, level)``: the disc speed below which ``level`` eigenvalues are
    unstable (the negative damping falls as the speed rises); **0.0** if they are not
    even at vanishing speed (stable everywhere), **math.inf** if they still are at
    rpm_max (default 1e4 rpm).

* ``compare_table3``: the model beside the paper's Table 3 (harness.paper): the
  agreement count and, for every differing cell, the model's critical force at that
  speed for the count in question, all for the parameter set given.

Units: clamp force F in N, disc speed in rpm, growth rates in 1/s, frequencies in Hz.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Dict, List, Sequence

import numpy as np
from scipy.optimize import brentq

from discbrake7dof.physics import RPM, Parameters

from harness.analysis import linear
from harness.errors import UsageError
from harness.paper import (NOT_COMPARED, PAPER_FORCES, PAPER_SPEEDS, PAPER_TABLE3, comparable,
                           paper_count)

#: default upper ends of the root searches
F_MAX = 1e7
RPM_MAX = 1e4


# --------------------------------------------------------------------------- grid input

def check_grid(forces: Sequence[float], speeds: Sequence[float]):
    """Validate a grid: non-empty, finite, forces >= 0 N; speeds [rpm] of either sign (a
    negative speed is reverse rotation, which mirrors the motion); raise UsageError."""
    for name, values, unit in (("force", forces, "N"), ("speed", speeds, "rpm")):
        if len(values) == 0:
            raise UsageError(f"the {name} list is empty: give at least one {name} in {unit}")
        for v in values:
            if not isinstance(v, (int, float)) or not math.isfinite(v):
                raise UsageError(f"{name} {v!r} is not a finite number ({unit})")
    bad = [f for f in forces if f < 0]
    if bad:
        raise UsageError(f"force {bad[0]:g} N is below 0 N: clamp forces must be >= 0")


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
    parameters: Parameters

    def paper(self) -> np.ndarray:
        """The paper's counts on this grid (-1 where the cell is not in Table 3, and everywhere
        when the grid's brake is not the paper's: harness.paper.comparable)."""
        out = np.full(self.n_unstable.shape, -1, dtype=int)
        if not comparable(self.parameters):
            return out
        for i, v in enumerate(self.speeds):
            for j, f in enumerate(self.forces):
                c = paper_count(f, v)
                out[i, j] = -1 if c is None else c
        return out

    @property
    def has_paper_cells(self) -> bool:
        """True if the grid's brake is the paper's and at least one cell is a Table 3 cell."""
        return bool(np.any(self.paper() >= 0))

    @property
    def touches_table3(self) -> bool:
        """True if at least one cell of the grid is a Table 3 cell (whatever the brake)."""
        return any(paper_count(f, v) is not None for v in self.speeds for f in self.forces)


def evaluate_grid(forces: Sequence[float] = PAPER_FORCES, speeds: Sequence[float] = PAPER_SPEEDS,
                  *, p: Parameters) -> StabilityGrid:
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

def ordered_real_part(F: float, rpm: float, level: int = 2, *, p: Parameters) -> float:
    """The level-th largest real part [1/s]: n_unstable >= level exactly when it is > 0.

    level 2 gives the growth rate's boundary (0 -> 2 unstable), 4 and 6 the next ones.
    """
    re = np.sort(linear.eigenvalues(F, rpm * RPM, p).real)[::-1]
    return float(re[level - 1])


def critical_force(rpm: float, level: int = 2, *, p: Parameters,
                   F_max: float = F_MAX) -> float:
    """Smallest clamp force [N] at which n_unstable reaches `level` at disc speed rpm.

    Root in F of the level-th largest real part by brentq, on [0, hi] with hi doubled
    from 1000 N (at most F_max). 0.0 if the count is reached at F = 0 already,
    math.inf if it is not reached by F_max (see the module docstring).
    """
    f = lambda F: ordered_real_part(F, rpm, level, p=p)
    if f(0.0) >= 0.0:
        return 0.0
    hi = min(1000.0, F_max)
    while f(hi) <= 0.0:
        if hi >= F_max:
            return math.inf
        hi = min(2.0 * hi, F_max)
    return float(brentq(f, 0.0, hi, xtol=1e-9, rtol=1e-13, maxiter=200))


def critical_speed(F: float, level: int = 2, *, p: Parameters,
                   rpm_max: float = RPM_MAX) -> float:
    """Disc speed [rpm] below which n_unstable >= level at clamp force F [N].

    Root in rpm of the level-th largest real part by brentq on [0, rpm_max] (at 0 the
    limit of the sliding linearization). 0.0 if the count is not reached even at
    vanishing speed (stable at every speed), math.inf if it is still reached at rpm_max
    (see the module docstring).
    """
    f = lambda v: ordered_real_part(F, v, level, p=p)
    if f(0.0) <= 0.0:
        return 0.0
    if f(rpm_max) > 0.0:
        return math.inf
    return float(brentq(f, 0.0, rpm_max, xtol=1e-9, rtol=1e-13, maxiter=200))


@dataclass
class BoundaryCurve:
    """Critical values along a swept variable, one column per unstable count level."""

    variable: str            # "rpm" (critical force vs speed) or "F" (critical speed vs force)
    values: np.ndarray
    critical: Dict[int, np.ndarray]
    parameters: Parameters   # the brake the curve belongs to


def force_boundary(speeds: Sequence[float], levels=(2, 4, 6), *, p: Parameters) -> BoundaryCurve:
    """Critical clamp force [N] vs disc speed [rpm] for each count level."""
    v = np.asarray(speeds, dtype=float)
    return BoundaryCurve("rpm", v, {k: np.array([critical_force(x, k, p=p) for x in v]) for k in levels}, p)


def speed_boundary(forces: Sequence[float], levels=(2, 4, 6), *, p: Parameters) -> BoundaryCurve:
    """Critical disc speed [rpm] vs clamp force [N] for each count level."""
    f = np.asarray(forces, dtype=float)
    return BoundaryCurve("F", f, {k: np.array([critical_speed(x, k, p=p) for x in f]) for k in levels}, p)


def boundary_curves(forces: Sequence[float], speeds: Sequence[float], p: Parameters,
                    max_rpm: float = 300.0, n_speeds: int = 301, n_forces: int = 201):
    """(force_boundary, speed_boundary) spanning a grid: speeds 0 .. max(max_rpm, grid),
    forces 0 .. max(grid forces, finite critical forces of n >= 2 on that speed range)."""
    fb = force_boundary(np.linspace(0.0, max(max_rpm, max(speeds)), n_speeds), p=p)
    c2 = fb.critical[2][np.isfinite(fb.critical[2])]
    f_hi = max(max(forces), float(c2.max()) if c2.size else 0.0)
    return fb, speed_boundary(np.linspace(0.0, f_hi, n_forces), p=p)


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


def compare_table3(p: Parameters) -> Table3Comparison:
    """The model's unstable counts for the paper's brake p on the paper's grid beside Table 3.
    UsageError for another brake (harness.paper.comparable: Table 3 is the paper's brake)."""
    if not comparable(p):
        raise UsageError(NOT_COMPARED)
    grid = evaluate_grid(PAPER_FORCES, PAPER_SPEEDS, p=p)
    paper = np.array(PAPER_TABLE3)
    diffs = []
    for i, v in enumerate(PAPER_SPEEDS):
        for j, f in enumerate(PAPER_FORCES):
            a, b = int(paper[i, j]), int(grid.n_unstable[i, j])
            if a != b:
                level = max(a, b)
                fc = critical_force(v, level, p=p)
                margin = (f - fc) / fc if 0.0 < fc < math.inf else float("nan")
                diffs.append(CellDifference(v, f, a, b, float(grid.growth_rate[i, j]), level, fc,
                                            margin))
    return Table3Comparison(grid, int(np.sum(paper == grid.n_unstable)), paper.size, diffs)


def boundary_words(d: CellDifference) -> str:
    """Where the model reaches the cell's level, in words: 'the model reaches 4 unstable at
    776.7 N, the cell is 9.9 % below it', or what is the case when there is no such force
    (reached at 0 N already; not reached up to F_MAX)."""
    fc = d.critical_force
    if math.isfinite(fc) and fc > 0.0:
        side = "above" if d.F > fc else "below"
        return (f"the model reaches {d.level} unstable at {fc:.1f} N, the cell is "
                f"{abs(d.margin) * 100:.1f} % {side} it")
    if fc == 0.0:
        return f"the model has {d.level} unstable already at 0 N"
    return f"the model does not reach {d.level} unstable up to {F_MAX:g} N"


def describe_difference(d: CellDifference) -> str:
    return (f"{d.rpm:g} rpm, {d.F:g} N: paper {d.paper}, model {d.model} "
            f"(growth rate {d.growth_rate:+.4g} 1/s); {boundary_words(d)}")
