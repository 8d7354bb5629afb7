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
    even at vanishing speed (stable everywhere for delta <= 1), **math.inf** if they still
    are at rpm_max (default 1e4 rpm);
  - ``unstable_band(F, level)``: for delta > 1 the friction slope vanishes at zero slip and
    peaks at a speed > 0 (slope_peak_rpm), so a brake stable at vanishing speed (critical
    speed 0.0) can be unstable in a band of speeds: its (lowest, highest) speed [rpm]
    (highest **math.inf** if still unstable at rpm_max), None if there is no band.
    ``speed_boundary`` gives such a force NaN as its critical speed (there is no single
    one) and the band beside it (``BoundaryCurve.bands``).

* ``force_boundary`` / ``speed_boundary`` (the curves: hundreds of speeds and forces) take
  these values through ``SlopeFamily``: the Jacobian depends on (F, Omega) only through the
  friction slope, so every level's boundary is one root of one function (checked against
  physics.jacobian; else, and for searches it does not cover, the direct path).
* ``compare_table3``: the model beside the paper's Table 3 (harness.paper): the
  agreement count and, for every differing cell, the model's critical force at that
  speed for the count in question, all for the parameter set given.

Units: clamp force F in N, disc speed in rpm, growth rates in 1/s, frequencies in Hz.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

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
    from scipy.optimize import brentq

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
    vanishing speed (stable at every speed for delta <= 1; for delta > 1 it may still be
    reached in a band of speeds: unstable_band), math.inf if it is still reached at
    rpm_max (see the module docstring).
    """
    from scipy.optimize import brentq

    f = lambda v: ordered_real_part(F, v, level, p=p)
    if f(0.0) <= 0.0:
        return 0.0
    if f(rpm_max) > 0.0:
        return math.inf
    return float(brentq(f, 0.0, rpm_max, xtol=1e-9, rtol=1e-13, maxiter=200))


def slope_peak_rpm(p: Parameters) -> float:
    """Disc speed [rpm] at which the friction slope |dmu/dv| (so the negative damping) is
    largest: 0 for delta <= 1 (it falls from zero slip on), omega_s ((delta - 1) / delta)^(1 /
    delta) for delta > 1 (it vanishes at zero slip: d/ds [s^(delta-1) exp(-s^delta)] = 0)."""
    if not p.delta > 1.0:
        return 0.0
    return p.omega_s * ((p.delta - 1.0) / p.delta) ** (1.0 / p.delta) / RPM


def unstable_band(F: float, level: int = 2, *, p: Parameters,
                  rpm_max: float = RPM_MAX) -> Optional[Tuple[float, float]]:
    """(lowest, highest) disc speed [rpm] between which n_unstable >= level at clamp force F
    [N] while it is not so at vanishing speed: a band around the friction slope's peak
    (slope_peak_rpm, delta > 1), by brentq on each side of it; highest math.inf if still
    unstable at rpm_max. None if there is no band: the count is reached at vanishing speed
    already (critical_speed's case) or nowhere (delta <= 1: the slope is largest at zero
    slip, so critical_speed says it all)."""
    from scipy.optimize import brentq

    f = lambda v: ordered_real_part(F, v, level, p=p)
    peak = min(slope_peak_rpm(p), rpm_max)
    if not peak > 0.0 or f(0.0) > 0.0 or f(peak) <= 0.0:
        return None
    lo = float(brentq(f, 0.0, peak, xtol=1e-9, rtol=1e-13, maxiter=200))
    if f(rpm_max) > 0.0:
        return lo, math.inf
    return lo, float(brentq(f, peak, rpm_max, xtol=1e-9, rtol=1e-13, maxiter=200))


@dataclass
class BoundaryCurve:
    """Critical values along a swept variable, one column per unstable count level.

    bands (a speed boundary of a brake with delta > 1 only, else None): per level the
    (lowest, highest) speeds [rpm] of the band in which the count is reached (unstable_band;
    nan where there is none); `critical` is nan where there is a band (no single speed)."""

    variable: str            # "rpm" (critical force vs speed) or "F" (critical speed vs force)
    values: np.ndarray
    critical: Dict[int, np.ndarray]
    parameters: Parameters   # the brake the curve belongs to
    bands: Optional[Dict[int, Tuple[np.ndarray, np.ndarray]]] = None


def force_boundary(speeds: Sequence[float], levels=(2, 4, 6), *, p: Parameters) -> BoundaryCurve:
    """Critical clamp force [N] vs disc speed [rpm] for each count level (critical_force's
    values, through the friction-slope family where it holds: SlopeFamily)."""
    v = np.asarray(speeds, dtype=float)
    fam = SlopeFamily.of(p)
    if fam is None:
        crit = {k: np.array([critical_force(x, k, p=p) for x in v]) for k in levels}
    else:
        crit = {k: np.array([fam.critical_force(x, k) for x in v]) for k in levels}
    return BoundaryCurve("rpm", v, crit, p)


def speed_boundary(forces: Sequence[float], levels=(2, 4, 6), *, p: Parameters) -> BoundaryCurve:
    """Critical disc speed [rpm] vs clamp force [N] for each count level (critical_speed's
    values, through the friction-slope family where it holds: SlopeFamily); for delta > 1
    also the bands of speeds [rpm] where the count is reached though not at vanishing speed
    (unstable_band), the critical speed nan there (BoundaryCurve.bands)."""
    f = np.asarray(forces, dtype=float)
    fam = SlopeFamily.of(p)
    if fam is None:
        crit = {k: np.array([critical_speed(x, k, p=p) for x in f]) for k in levels}
    else:
        crit = {k: fam.critical_speeds(f, k) for k in levels}
    if not slope_peak_rpm(p) > 0.0:
        return BoundaryCurve("F", f, crit, p)
    bands = {}
    for k in levels:
        if fam is None:
            found = [unstable_band(x, k, p=p) for x in f]
            lo = np.array([math.nan if b is None else b[0] for b in found])
            hi = np.array([math.nan if b is None else b[1] for b in found])
        else:
            lo, hi = fam.unstable_bands(f, k)
        bands[k] = (lo, hi)
        crit[k] = np.where(np.isnan(lo), crit[k], math.nan)
    return BoundaryCurve("F", f, crit, p, bands)


def critical_forces(speeds: Sequence[float], levels=(2, 4, 6), *, p: Parameters) -> Dict[int, List[float]]:
    """{level: [critical_force(rpm, level) for rpm in speeds]} [N], through SlopeFamily where it
    holds (many speeds of one brake: the boundary's cost is one family, not a brentq each)."""
    return {k: list(map(float, force_boundary(speeds, (k,), p=p).critical[k])) for k in levels}


# --------------------------------------------------------------------------- the fast path

def bisect(f, a: float, b: float, *, xtol: float, rtol: float, size: int = 1) -> np.ndarray:
    """Roots of `size` functions at once by bisection: f(x) maps an array x (one value per
    function) to their values, each <= 0 at a and > 0 at b (a < b). Each root to within
    xtol + rtol |x| (brentq's tolerance), at most 200 halvings."""
    lo, hi = np.full(size, float(a)), np.full(size, float(b))
    for _ in range(200):
        if np.all(hi - lo <= xtol + rtol * np.maximum(np.abs(lo), np.abs(hi))):
            break
        mid = 0.5 * (lo + hi)
        up = np.asarray(f(mid)) > 0.0
        hi, lo = np.where(up, mid, hi), np.where(up, lo, mid)
    return 0.5 * (lo + hi)


def _effective_omega(rpm: float, p: Parameters) -> float:
    """The disc speed [rad/s] the linearization is taken at for rpm (linear.eigenvalues: the
    limit Omega -> 0+ at 0 for delta < 1)."""
    Omega = float(rpm) * RPM
    if Omega == 0.0 and p.delta < 1.0:
        Omega = linear.ZERO_SPEED_LIMIT * p.omega_s
    return Omega


class SlopeFamily:
    """The sliding linearization as a function of the friction slope alone.

    Eqs. 10-12: the clamp force F [N] and the disc speed Omega [rad/s] enter the Jacobian
    only through the friction slope n = physics.negative_damping(F, Omega) [N.s/m]
    (F Delta mu mu'(s) / R_E, folded into the linings' tangential damping), so
    A(F, Omega) = A0 + n E. This is not assumed: ``of`` builds A0 and E from
    physics.jacobian and checks the identity at operating points across the range (else
    None: the callers then take the direct path). The level-th largest real part is then
    one function h_level(n), and the boundary of every speed and force is the one root n*
    of it: critical_force(rpm) = n* / n(1 N, rpm), critical_speed(F) the speed where
    n(F, rpm) = n*. That holds where h_level changes sign once, from <= 0 to > 0, over the
    slopes a search reaches (h is scanned densely, PER_DECADE points a decade, on [0, n_top],
    n_top the slope at F_MAX and the slope's largest speed), which is
    where the direct path's brentq on each bracket finds that same root: a query whose
    search reaches a second sign change (level 6 turns stable again at slopes of ~1e4 N.s/m,
    clamp forces ~1e5 N) takes the direct path. The 0 / inf conventions are evaluated as
    the direct path does, on h at the bracket ends.
    """

    #: points per decade of the slope scan
    PER_DECADE = 24
    #: relative tolerance of the identity check
    IDENTITY_RTOL = 1e-12

    def __init__(self, p: Parameters, A0: np.ndarray, E: np.ndarray, n_top: float):
        self.p, self.A0, self.E, self.n_top = p, A0, E, n_top
        self.roots: Dict[int, float] = {}

    _cache: Dict[Parameters, "SlopeFamily | None"] = {}

    @classmethod
    def of(cls, p: Parameters) -> "SlopeFamily | None":
        """The family of brake p (cached per parameter set), or None where the identity or
        the single crossing does not hold."""
        try:
            return cls._cache[p]
        except KeyError:
            pass
        except TypeError:  # an unhashable parameter set: build it each time
            return cls._build(p)
        fam = cls._cache[p] = cls._build(p)
        if len(cls._cache) > 64:
            cls._cache.pop(next(iter(cls._cache)))
        return fam

    @classmethod
    def _build(cls, p: Parameters) -> "SlopeFamily | None":
        from discbrake7dof import physics

        def J(F, rpm):
            return np.array(physics.jacobian(float(F), _effective_omega(rpm, p), p))

        def slope(F, rpm):
            return physics.negative_damping(float(F), _effective_omega(rpm, p), p)

        n_ref = slope(1000.0, 150.0)
        if not (math.isfinite(n_ref) and n_ref > 0.0):
            return None
        A0 = J(0.0, 150.0)
        E = (J(1000.0, 150.0) - A0) / n_ref
        # the speeds and forces the searches reach: the slope's largest value over them
        rpms = np.concatenate([[0.0], np.geomspace(1e-6, RPM_MAX, 400)])
        g = np.array([slope(1.0, v) for v in rpms])
        if not np.all(np.isfinite(g)):
            return None
        n_top = F_MAX * float(g.max())
        for F, rpm in ((0.0, 0.0), (1.0, 0.0), (F_MAX, 0.0), (500.0, 25.0), (1e4, 1e3),
                       (1.0, RPM_MAX), (3e3, 7.5), (F_MAX, float(rpms[int(np.argmax(g))]))):
            A = J(F, rpm)
            if not np.allclose(A, A0 + slope(F, rpm) * E, rtol=cls.IDENTITY_RTOL,
                               atol=cls.IDENTITY_RTOL * float(np.abs(A).max())):
                return None
        fam = cls(p, A0, E, n_top)
        fam._scan()
        return fam

    def real_parts(self, n) -> np.ndarray:
        """Real parts [1/s] of the eigenvalues at slopes n [N.s/m], each row sorted largest
        first (one stacked eigvals call)."""
        n = np.atleast_1d(np.asarray(n, dtype=float))
        lam = np.linalg.eigvals(self.A0[None, :, :] + n[:, None, None] * self.E[None, :, :])
        return -np.sort(-lam.real, axis=1)

    def h(self, n: float, level: int) -> float:
        """The level-th largest real part [1/s] at slope n (ordered_real_part's value)."""
        return float(self.real_parts([n])[0, level - 1])

    def _scan(self) -> None:
        """Each level's crossings of h over [0, n_top]: roots[level] = (h(0) > 0, the first
        root n* [N.s/m] (math.inf if none), the slope below which it is the only one: the
        last scanned slope before the next sign change, math.inf if none)."""
        decades = max(1, int(math.ceil(math.log10(self.n_top) + 12)))
        n = np.concatenate([[0.0], np.geomspace(self.n_top * 1e-12, self.n_top,
                                                decades * self.PER_DECADE)])
        re = self.real_parts(n)
        for level in (2, 4, 6):
            h = re[:, level - 1]
            zero = np.flatnonzero(h == 0.0)
            pos = h > 0.0
            flips = list(np.flatnonzero(pos[1:] != pos[:-1]))
            limit = float(n[zero[0]]) if zero.size else math.inf
            if pos[0]:
                root = 0.0
                if flips:
                    limit = min(limit, float(n[flips[0]]))
            elif flips:
                a, b = float(n[flips[0]]), float(n[flips[0] + 1])
                root = float(bisect(lambda x: self.real_parts(x)[:, level - 1], a, b,
                                    xtol=1e-15 * b, rtol=1e-15)[0])
                if len(flips) > 1:
                    limit = min(limit, float(n[flips[1]]))
            else:
                root = math.inf
            self.roots[level] = (bool(pos[0]), root, limit)

    def critical_force(self, rpm: float, level: int = 2) -> float:
        """critical_force(rpm, level) [N] (its conventions: 0.0, math.inf): the direct path's
        answer where the slopes its search reaches hold the one root only, else the direct
        path itself."""
        pos0, r, limit = self.roots[level]
        if pos0:           # h(0) > 0: reached at F = 0
            return 0.0
        g = float(self._slope(1.0, rpm))
        if r == math.inf or g * F_MAX <= r:  # not reached by F_max: h(F_max g) <= 0
            if g * F_MAX < limit:
                return math.inf
        elif max(1000.0 * g, 2.0 * r) < limit:   # the doubled bracket's top is below the next root
            return r / g
        return critical_force(rpm, level, p=self.p)

    def critical_speed(self, F: float, level: int = 2) -> float:
        """critical_speed(F, level) [rpm] (its conventions: 0.0, math.inf), as critical_force:
        the direct path where the slopes reached hold more than the one root."""
        return float(self.critical_speeds([F], level)[0])

    def critical_speeds(self, forces, level: int = 2) -> np.ndarray:
        """critical_speed(F, level) [rpm] for every clamp force F [N] of forces: the ends by
        the direct path's rules, the roots n(F, rpm) = n* by one bisection of them all."""
        forces = np.asarray(forces, dtype=float)
        out = np.empty(forces.size)
        pos0, r, limit = self.roots[level]
        g0, g_end = self._slope(1.0, 0.0), self._slope(1.0, RPM_MAX)
        inner = []
        for i, F in enumerate(forces):
            if not (0.0 <= F <= F_MAX and F * self.n_top / F_MAX < limit):
                out[i] = critical_speed(float(F), level, p=self.p)
            elif pos0:                # unstable at every slope reached: still so at rpm_max
                out[i] = math.inf
            elif not F * g0 > r:      # h(F g(0)) <= 0
                out[i] = 0.0
            elif F * g_end > r:       # h(F g(rpm_max)) > 0
                out[i] = math.inf
            else:
                inner.append(i)
        if inner:
            Fi = forces[inner]
            # the slope falls through n* from above: n* - n(F, rpm) rises through 0
            out[inner] = bisect(lambda v: r - Fi[:len(v)] * self._slopes(v), 0.0, RPM_MAX,
                                xtol=1e-9, rtol=1e-13, size=len(inner))
        return out

    def unstable_bands(self, forces, level: int = 2) -> Tuple[np.ndarray, np.ndarray]:
        """unstable_band(F, level) [rpm] for every clamp force F [N] of forces, as (lowest,
        highest) arrays, nan where there is no band: the slope n(F, rpm) rises through n*
        below the slope's peak and falls through it above (one bisection of them all for
        each side), the direct path where the slopes reached hold more than the one root."""
        forces = np.asarray(forces, dtype=float)
        lo, hi = np.full(forces.size, math.nan), np.full(forces.size, math.nan)
        pos0, r, limit = self.roots[level]
        peak = min(slope_peak_rpm(self.p), RPM_MAX)
        if not peak > 0.0:
            return lo, hi
        g_peak, g_end = self._slope(1.0, peak), self._slope(1.0, RPM_MAX)
        inner = []
        for i, F in enumerate(forces):
            if not (0.0 <= F <= F_MAX and F * self.n_top / F_MAX < limit):
                band = unstable_band(float(F), level, p=self.p)
                if band is not None:
                    lo[i], hi[i] = band
            elif not pos0 and F * g_peak > r:   # h(F g(peak)) > 0, h(F g(0)) = h(0) <= 0
                inner.append(i)
        if inner:
            Fi = forces[inner]
            lo[inner] = bisect(lambda v: Fi[:len(v)] * self._slopes(v) - r, 0.0, peak,
                               xtol=1e-9, rtol=1e-13, size=len(inner))
            beyond = Fi * g_end > r             # still unstable at rpm_max
            falls = [j for j, b in zip(inner, beyond) if not b]
            hi[[j for j, b in zip(inner, beyond) if b]] = math.inf
            if falls:
                Ff = forces[falls]
                hi[falls] = bisect(lambda v: r - Ff[:len(v)] * self._slopes(v), peak, RPM_MAX,
                                   xtol=1e-9, rtol=1e-13, size=len(falls))
        return lo, hi

    def _slopes(self, rpms) -> np.ndarray:
        return np.array([self._slope(1.0, float(v)) for v in rpms])

    def _slope(self, F: float, rpm: float) -> float:
        from discbrake7dof import physics

        return physics.negative_damping(float(F), _effective_omega(rpm, self.p), self.p)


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


def compare_table3(p: Parameters, grid: StabilityGrid | None = None) -> Table3Comparison:
    """The model's unstable counts for the paper's brake p on the paper's grid beside Table 3.
    UsageError for another brake (harness.paper.comparable: Table 3 is the paper's brake).
    grid: a grid already evaluated for p; taken as it is when it is the paper's grid (the
    default grid of stability), else the paper's grid is evaluated."""
    if not comparable(p):
        raise UsageError(NOT_COMPARED)
    if not (grid is not None and grid.parameters == p
            and list(grid.forces) == [float(f) for f in PAPER_FORCES]
            and list(grid.speeds) == [float(v) for v in PAPER_SPEEDS]):
        grid = evaluate_grid(PAPER_FORCES, PAPER_SPEEDS, p=p)
    paper = np.array(PAPER_TABLE3)
    diffs = []
    for i, v in enumerate(PAPER_SPEEDS):
        for j, f in enumerate(PAPER_FORCES):
            a, b = int(paper[i, j]), int(grid.n_unstable[i, j])
            if a != b:
                level = max(a, b)
                fam = SlopeFamily.of(p)
                fc = critical_force(v, level, p=p) if fam is None else fam.critical_force(v, level)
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
