"""The smallest parameter change that makes an operating envelope quiet with a margin.

An **envelope** is a set of operating points (line pressure P [Pa], disc speed [rpm]); the
clamp force follows the brake's piston area, F = P A_piston (harness.units). The brake is
quiet at a point with margin m when the critical force at its speed
(harness.analysis.boundary.critical_force, level 2: the first unstable pair) is at least
(1 + m) times its clamp force:

    margin_i = F_crit(rpm_i) / F_i - 1  >= m        (inf where no force is unstable)

``design`` looks for the change of the free parameters, as relative changes
r_j = p_j / p_j0 - 1 inside their limits, with the smallest **Euclidean norm of the relative
changes** ||r||_2 for which every point has margin >= m: SLSQP on the constraints
ln F_crit,i - ln F_i - ln(1 + m) >= 0 with their analytic gradients (the critical force's
elasticities of harness.analysis.sensitivity), started from no change and from the best
points of a seeded sample of the box. If no change inside the limits reaches the margin it
maximizes the worst margin instead and names the points that block (their margin stays below
m at that best reachable set).

Units: P [Pa], F [N], rpm; margins and changes are relative (0.1 = 10 %).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np
from scipy.optimize import minimize

from discbrake7dof.physics import Parameters

from harness import units
from harness.analysis import boundary, plausibility
from harness.analysis import sensitivity as S
from harness.errors import UsageError
from harness.operating_point import PARAMETER_NAMES
from harness.paper import DYNAMOMETER_DRAGS, ROLLING_RADIUS

#: the norm minimized (what countermeasure.json says)
NORM = "L2 norm of the relative changes, sqrt(sum_j (p_j/p_j0 - 1)^2)"
#: the margin is met with this much to spare [relative], so that rounding never leaves a
#: reported solution a hair below it
SLACK = 1e-6
#: cap of ln(F_crit / F) where no force is unstable (F_crit = inf)
_LN_CAP = math.log(boundary.F_MAX)
#: the parameters of the brake torque per line pressure, 2 mu_c A_piston R_E
TORQUE_PARAMETERS = ("A_piston", "R_E", "mu_c")
#: how closely hold_torque holds the torque per MPa [relative]
TORQUE_TOLERANCE = 1e-9


@dataclass(frozen=True)
class EnvelopePoint:
    """An operating point of the envelope: line pressure [Pa], disc speed [rpm]."""

    pressure: float
    rpm: float
    label: str = ""

    @property
    def pressure_mpa(self) -> float:
        return units.mpa_from_pa(self.pressure)

    def force(self, p: Parameters) -> float:
        return units.force_from_pressure(self.pressure, p)

    def describe(self, rolling_radius: float = ROLLING_RADIUS) -> str:
        return (f"{self.pressure_mpa:g} MPa, {self.rpm:.4g} rpm "
                f"({units.kmh_from_rpm(self.rpm, rolling_radius):.3g} km/h)"
                + (f" [{self.label}]" if self.label else ""))


def in_model_range(pt: EnvelopePoint) -> bool:
    """A point the linear analysis can judge: a sliding disc (0 < rpm < boundary.RPM_MAX) and
    a plausible line pressure (harness.units.PLAUSIBLE)."""
    lo, hi = units.PLAUSIBLE_PRESSURE_FLOOR, units.PLAUSIBLE["pressure"]["hi"]
    return 0.0 < abs(pt.rpm) < boundary.RPM_MAX and lo <= pt.pressure <= hi


def default_envelope(rolling_radius: float = ROLLING_RADIUS) -> List[EnvelopePoint]:
    """The drag points of the paper's dynamometer matrix (harness.paper.DYNAMOMETER_DRAGS)
    that lie in the model's range (in_model_range), each labelled with what the paper's
    dynamometer heard there (on the paper's brake: beside another brake's verdict it is
    that brake's test point, not its finding)."""
    pts = [EnvelopePoint(d.pressure, units.rpm_from_kmh(d.speed_kmh, rolling_radius),
                         f"paper's dyno drag {d.speed_kmh:g} km/h, "
                         f"{'squeal' if d.squeal else 'quiet'} on the paper's brake")
           for d in DYNAMOMETER_DRAGS]
    return [pt for pt in pts if in_model_range(pt)]


def grid_envelope(pressures: Sequence[float], speeds: Sequence[float]) -> List[EnvelopePoint]:
    """Every (pressure [Pa], speed [rpm]) pair."""
    return [EnvelopePoint(float(P), float(v)) for v in speeds for P in pressures]


def read_envelope(path, rolling_radius: float = ROLLING_RADIUS) -> List[EnvelopePoint]:
    """Envelope points from a CSV: pressure[MPa] (or another pressure unit) and speed[km/h]
    or rpm, one point per row."""
    t = units.read_columns(path, [("pressure",), ("speed", "rpm")], bare_units={"rpm": "rpm"})
    units.check_plausible("pressure", t.columns["pressure"], t.units["pressure"], str(t.path))
    out = []
    for i in range(len(t)):
        P = float(t.columns["pressure"][i])
        rpm = (units.rpm_from_rad_s(t.columns["rpm"][i]) if t.has("rpm") else
               units.rpm_from_kmh(t.columns["speed"][i] / units.KMH, rolling_radius))
        out.append(EnvelopePoint(P, rpm, f"line {int(t.lines[i])}"))
    return out


def check_envelope(points: Sequence[EnvelopePoint]) -> None:
    if not points:
        raise UsageError("the envelope is empty: give --pressures and --speeds(-kmh), or "
                         "--envelope FILE.csv")
    bad = [pt for pt in points if not in_model_range(pt)]
    if bad:
        lo, hi = units.PLAUSIBLE_PRESSURE_FLOOR, units.PLAUSIBLE["pressure"]["hi"]
        raise UsageError(f"envelope point {bad[0].describe()} is outside the model's range "
                         f"(disc speed > 0 and < {boundary.RPM_MAX:g} rpm, pressure "
                         f"{units.mpa_from_pa(lo):g}..{units.mpa_from_pa(hi):g} MPa)")


# --------------------------------------------------------------------------- margins

def margin(pt: EnvelopePoint, p: Parameters) -> float:
    """F_crit(rpm) / F - 1 at an envelope point (inf where no force is unstable)."""
    fc = boundary.critical_force(pt.rpm, level=2, p=p)
    F = pt.force(p)
    if math.isinf(fc):
        return math.inf
    return fc / F - 1.0 if F > 0 else math.inf


def margins(points: Sequence[EnvelopePoint], p: Parameters) -> np.ndarray:
    return np.array([margin(pt, p) for pt in points])


# --------------------------------------------------------------------------- the change

@dataclass
class Limits:
    """The free parameters and the range of each as relative changes [lo, hi] of its base."""

    names: Tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    base: Parameters

    def parameters(self, r) -> Parameters:
        r = np.clip(np.asarray(r, dtype=float), self.lower, self.upper)
        return self.base.with_values(**{n: float(getattr(self.base, n)) * (1.0 + x)
                                        for n, x in zip(self.names, r)})

    def values(self, r) -> Dict[str, float]:
        p = self.parameters(r)
        return {n: float(getattr(p, n)) for n in self.names}


def make_limits(free: Sequence[str], base: Parameters, max_change: Optional[float] = None,
                bounds: Optional[Mapping[str, Tuple[float, float]]] = None) -> Limits:
    """Relative ranges of the free parameters: --bounds NAME=LO:HI (SI) where given, else
    +-max_change; each end must give a valid brake (UsageError naming the one that does not)."""
    bounds = dict(bounds or {})
    extra = [n for n in bounds if n not in free]
    if extra:
        raise UsageError(f"--bounds {extra[0]}: not a free parameter (--free {','.join(free)})")
    lo, hi = [], []
    for n in free:
        if n not in PARAMETER_NAMES:
            raise UsageError(f"--free {n}: not a physics parameter of the FMU")
        v = float(getattr(base, n))
        if v <= 0:
            raise UsageError(f"--free {n}: its value is {v:g}; a relative change of 0 needs a "
                             "value > 0")
        if n in bounds:
            a, b = bounds[n]
            if not a <= v <= b:
                raise UsageError(f"--bounds {n}={a:g}:{b:g} does not contain its current value "
                                 f"{v:g}")
            ra, rb = a / v - 1.0, b / v - 1.0
        else:
            if max_change is None:
                raise UsageError(f"give a limit for {n}: --max-change or --bounds {n}=LO:HI")
            ra, rb = -max_change, max_change
        for end in (ra, rb):
            try:
                base.with_values(**{n: v * (1.0 + end)}).validated()
            except ValueError as exc:
                raise UsageError(f"the limit of {n} ({v * (1 + end):g}) is not a valid "
                                 f"brake: {exc}") from None
        lo.append(ra)
        hi.append(rb)
    return Limits(tuple(free), np.array(lo), np.array(hi), base)


def _constraints(points, limits: Limits, m, r) -> tuple[np.ndarray, np.ndarray]:
    """(c, dc/dr): c_i = ln F_crit,i - ln F_i - ln(1 + m_i) and its analytic gradient
    (m: one margin, or one per point)."""
    p = limits.parameters(r)
    r = np.clip(np.asarray(r, dtype=float), limits.lower, limits.upper)
    c = np.empty(len(points))
    J = np.zeros((len(points), len(limits.names)))
    targets = np.log1p(np.broadcast_to(np.asarray(m, dtype=float), (len(points),)))
    for i, pt in enumerate(points):
        target = targets[i]
        F = pt.force(p)
        fc = boundary.critical_force(pt.rpm, level=2, p=p)
        lnF = math.log(F)
        if math.isinf(fc):
            c[i] = _LN_CAP - lnF - target
            continue
        if fc <= 0.0:
            c[i] = -_LN_CAP
            continue
        c[i] = math.log(fc) - lnF - target
        e = S.critical_force_elasticities(pt.rpm, p, F_crit=fc)
        for j, n in enumerate(limits.names):
            de = e[n] - (1.0 if n == "A_piston" else 0.0)  # F = P A_piston
            J[i, j] = de / (1.0 + r[j])
    return c, J


def _torque_log_change(limits: Limits, r) -> tuple[float, np.ndarray]:
    """(ln T/T0, its gradient in r) of the torque per MPa T = 2 mu_c A_piston R_E: the sum of
    ln(1 + r_j) over the free parameters of TORQUE_PARAMETERS."""
    r = np.asarray(r, dtype=float)
    g = np.array([1.0 / (1.0 + x) if n in TORQUE_PARAMETERS else 0.0
                  for n, x in zip(limits.names, r)])
    h = sum(math.log1p(x) for n, x in zip(limits.names, r) if n in TORQUE_PARAMETERS)
    return float(h), g


def _project(limits: Limits, r, hold_torque: bool) -> np.ndarray:
    """r inside the limits and, with hold_torque, moved onto T = T0 exactly (the optimizer's
    last ~1e-10 of ln T/T0 shared equally by the free torque parameters)."""
    r = np.clip(np.asarray(r, dtype=float), limits.lower, limits.upper)
    idx = [j for j, n in enumerate(limits.names) if n in TORQUE_PARAMETERS]
    if hold_torque and idx:
        h = _torque_log_change(limits, r)[0]
        for j in idx:
            r[j] = math.expm1(math.log1p(r[j]) - h / len(idx))
        r = np.clip(r, limits.lower, limits.upper)
    return r


def _holds(limits: Limits, r, hold_torque: bool) -> bool:
    return not hold_torque or abs(_torque_log_change(limits, r)[0]) <= TORQUE_TOLERANCE


@dataclass
class Countermeasure:
    """The result of ``design``."""

    points: List[EnvelopePoint]
    limits: Limits
    margin: float
    feasible: bool
    change: Dict[str, float]                #: relative change per free parameter
    parameters: Parameters                  #: the changed brake (all parameters)
    margin_before: np.ndarray
    margin_after: np.ndarray
    norm_value: float                       #: ||r||_2 of the change
    blocking: List[int] = field(default_factory=list)   #: points below the margin (infeasible)
    best_margin: float = math.nan           #: worst margin reached by the change
    required: Optional[np.ndarray] = None   #: the margin each point had to reach
    robust: Optional["Robust"] = None       #: the probability requirement, if any
    probability_before: Optional[np.ndarray] = None   #: Monte Carlo P(unstable) per point
    probability_after: Optional[np.ndarray] = None
    hold_torque: bool = False               #: the torque per MPa was held (a constraint)
    #: the changed brake's findings of the checks of the brake as a whole
    #: (harness.analysis.plausibility) at the envelope's points: a proposal with findings is
    #: not a brake that can be built
    findings: List[plausibility.Finding] = field(default_factory=list)

    @property
    def norm(self) -> str:
        return NORM

    @property
    def torque_before(self) -> float:
        """Brake torque per line pressure of the base brake, 2 mu_c A_piston R_E [N m/MPa]."""
        return plausibility.torque_per_mpa(self.limits.base)

    @property
    def torque_after(self) -> float:
        """Brake torque per line pressure of the changed brake [N m/MPa]."""
        return plausibility.torque_per_mpa(self.parameters)

    @property
    def torque_change(self) -> float:
        """Relative change of the torque per MPa, T_after / T_before - 1."""
        return self.torque_after / self.torque_before - 1.0


def _sample(limits: Limits, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    k = len(limits.names)
    u = rng.random((n, k))
    pts = limits.lower + u * (limits.upper - limits.lower)
    corners = [np.where(np.array([(b >> j) & 1 for j in range(k)]), limits.upper, limits.lower)
               for b in range(2 ** k)] if k <= 6 else []
    axes = []
    for j in range(k):
        for end in (limits.lower[j], limits.upper[j]):
            a = np.zeros(k)
            a[j] = end
            axes.append(a)
    return np.vstack([np.zeros(k), *axes, *corners, pts])


def _findings(points, p: Parameters) -> List[plausibility.Finding]:
    """The plausibility findings of a proposed brake at the envelope's points (no unit slip
    named: the optimizer typed no unit)."""
    return [replace(f, slip="") for f in
            plausibility.findings(p, forces=[pt.force(p) for pt in points],
                                  speeds_rpm=[pt.rpm for pt in points])]


def design(points: Sequence[EnvelopePoint], limits: Limits, m, samples: int = 24,
           seed: int = 0, hold_torque: bool = False) -> Countermeasure:
    """The smallest change (NORM) of the free parameters inside their limits for which every
    envelope point has margin >= m (one margin, or one per point); else the change with the
    best worst margin (see the module docstring). hold_torque: keep the brake torque per line
    pressure 2 mu_c A_piston R_E as it is (an equality constraint on the free ones of
    TORQUE_PARAMETERS: the driver's pedal feel and the vehicle's brake balance stay)."""
    points = list(points)
    check_envelope(points)
    m_arr = np.broadcast_to(np.asarray(m, dtype=float), (len(points),)).copy()
    if not (np.all(np.isfinite(m_arr)) and np.all(m_arr > -1.0)):
        raise UsageError(f"--margin must be > -100 %, got {m!r}")
    m_base = float(m_arr.min())
    k = len(limits.names)
    box = list(zip(limits.lower, limits.upper))
    m_eff = m_arr + SLACK
    before = margins(points, limits.base)

    cache: dict = {}

    def cons(r):
        key = tuple(np.round(np.asarray(r, dtype=float), 15))
        if key not in cache:
            cache[key] = _constraints(points, limits, m_eff, r)
        return cache[key]

    hold = bool(hold_torque) and any(n in TORQUE_PARAMETERS for n in limits.names)
    held = ([{"type": "eq", "fun": lambda r: _torque_log_change(limits, r)[0],
              "jac": lambda r: _torque_log_change(limits, r)[1]}] if hold else [])
    starts = _sample(limits, samples, seed)
    worst = np.array([cons(r)[0].min() for r in starts])
    usable = np.array([_holds(limits, r, hold) for r in starts])

    # 1. minimum norm among the changes that meet the margin
    best = None
    norms = [float(np.linalg.norm(s)) if w >= 0 else np.inf for s, w in zip(starts, worst)]
    feasible_starts = [starts[i] for i in np.argsort(norms)[:4] if worst[i] >= 0]
    for x0 in [np.zeros(k)] + feasible_starts + [starts[int(np.argmax(worst))]]:
        res = minimize(lambda r: float(r @ r), x0, jac=lambda r: 2.0 * r, method="SLSQP",
                       bounds=box, constraints=[{"type": "ineq", "fun": lambda r: cons(r)[0],
                                                 "jac": lambda r: cons(r)[1]}] + held,
                       options={"maxiter": 200, "ftol": 1e-12})
        r = _project(limits, res.x, hold)
        if cons(r)[0].min() >= -SLACK / 2 and _holds(limits, r, hold) \
                and (best is None or r @ r < best @ best):
            best = r
    for i in np.flatnonzero((worst >= 0) & usable):  # a sampled change that works: a fallback
        if best is None or starts[i] @ starts[i] < best @ best:
            best = starts[i]
    if best is not None:
        p_new = limits.parameters(best)
        after = margins(points, p_new)
        return Countermeasure(points, limits, m_base, True,
                              dict(zip(limits.names, map(float, best))), p_new, before, after,
                              float(np.linalg.norm(best)), best_margin=float(after.min()),
                              required=m_arr, hold_torque=bool(hold_torque),
                              findings=_findings(points, p_new))

    # 2. nothing meets the margin: the best reachable worst margin (maximin over the box)
    i0 = int(np.argmax(np.where(usable, worst, -np.inf)))  # the zero change always holds
    x0 = starts[i0]
    t0 = float(worst[i0])
    res = minimize(lambda z: -z[-1], np.append(x0, t0),
                   jac=lambda z: np.append(np.zeros(k), -1.0), method="SLSQP",
                   bounds=box + [(None, None)],
                   constraints=[{"type": "ineq", "fun": lambda z: cons(z[:-1])[0] - z[-1],
                                 "jac": lambda z: np.hstack([cons(z[:-1])[1],
                                                             -np.ones((len(points), 1))])}]
                   + [{"type": "eq", "fun": lambda z: _torque_log_change(limits, z[:-1])[0],
                       "jac": lambda z: np.append(_torque_log_change(limits, z[:-1])[1], 0.0)}
                      for _ in held],
                   options={"maxiter": 200, "ftol": 1e-12})
    r = _project(limits, res.x[:-1], hold)
    if cons(r)[0].min() < t0 or not _holds(limits, r, hold):
        r = x0
    p_new = limits.parameters(r)
    after = margins(points, p_new)
    blocking = [i for i, a in enumerate(after) if a < m_arr[i]]
    return Countermeasure(points, limits, m_base, False, dict(zip(limits.names, map(float, r))),
                          p_new, before, after, float(np.linalg.norm(r)), blocking,
                          best_margin=float(after.min()), required=m_arr,
                          hold_torque=bool(hold_torque), findings=_findings(points, p_new))


def worst_points(cm: Countermeasure, n: int) -> List[int]:
    """Indices of the n points with the smallest margin before, and of the n with the smallest
    margin after the change (the points the FMU checks), in envelope order."""
    lo_b = list(np.argsort(cm.margin_before, kind="stable")[:n])
    lo_a = list(np.argsort(cm.margin_after, kind="stable")[:n])
    return sorted({int(i) for i in lo_b + lo_a})


# --------------------------------------------------------------------------- robust option

@dataclass(frozen=True)
class Robust:
    """The probability requirement: P(unstable) <= probability at every envelope point under
    the Stribeck fit's uncertainty (harness.analysis.uncertainty.monte_carlo: `samples` seeded
    draws of mu_c, delta_mu, omega_s from `covariance` (a friction fit's, read_covariance) or
    Table 1's independent standard errors). max_memory [GiB]: the largest Monte Carlo it may
    run (harness.analysis.uncertainty.check_memory; None: harness.limits'
    DEFAULT_MAX_MEMORY_GIB), refused before the first sample is drawn."""

    probability: float
    samples: int = 2000
    seed: int = 0
    covariance: Optional[np.ndarray] = None
    max_memory: Optional[float] = None


def instability_probability(points: Sequence[EnvelopePoint], p: Parameters, robust: Robust
                            ) -> tuple[np.ndarray, np.ndarray]:
    """(P(unstable) per point, F_crit / (the robust.probability quantile of the sampled F_crit)
    per point) for the brake p, by the uncertainty verb's Monte Carlo."""
    from harness.analysis import uncertainty as unc

    forces = sorted({pt.force(p) for pt in points})
    speeds = sorted({pt.rpm for pt in points})
    res = unc.monte_carlo(robust.samples, robust.seed, forces=forces, speeds=speeds, base=p,
                          scheduler="serial", workers=1, covariance=robust.covariance,
                          max_memory=robust.max_memory)
    prob, ratio = [], []
    for pt in points:
        i, j = speeds.index(pt.rpm), forces.index(pt.force(p))
        prob.append(float(res.probability[i, j]))
        q = float(np.quantile(res.f_crit[:, i], robust.probability))
        fc = boundary.critical_force(pt.rpm, level=2, p=p)
        ratio.append(fc / q if math.isfinite(fc) and q > 0 else 1.0)
    return np.array(prob), np.array(ratio)


def design_robust(points: Sequence[EnvelopePoint], limits: Limits, m: float, robust: Robust,
                  iterations: int = 6, hold_torque: bool = False) -> Countermeasure:
    """design with, at every point, the margin m and P(unstable) <= robust.probability.

    The probability requirement becomes a margin per point: the nominal critical force must
    exceed the clamp force by the ratio of the nominal F_crit to the P-quantile of the sampled
    F_crit (which hardly depends on the change); design is re-run with those margins until
    the Monte Carlo of the changed brake meets the probability (at most `iterations` times)."""
    if not 0.0 < robust.probability < 1.0:
        raise UsageError(f"--probability must be between 0 and 1, got {robust.probability:g}")
    points = list(points)
    prob_before, _ = instability_probability(points, limits.base, robust)
    required = np.full(len(points), float(m))
    cm = None
    for _ in range(iterations):
        cm = design(points, limits, required, hold_torque=hold_torque)
        prob, ratio = instability_probability(points, cm.parameters, robust)
        cm.probability_before, cm.probability_after = prob_before, prob
        if not cm.feasible or np.all(prob <= robust.probability):
            break
        required = np.maximum(required, ratio * (1.0 + 1e-3) - 1.0)
    cm.margin = float(m)
    cm.robust = robust
    if cm.feasible and np.any(cm.probability_after > robust.probability):
        cm.feasible = False
        cm.blocking = [i for i, x in enumerate(cm.probability_after) if x > robust.probability]
    return cm
