"""The Stribeck law fitted to a user's friction measurements (paper eq. 7, Table 1, Figure 3).

    mu(v) = mu_c + delta_mu * exp(-(|v| / omega_s) ** delta)

v is the slip speed as a disc angular speed [rad/s] (what the FMU uses; a slip speed in
m/s is v * R_E), omega_s the Stribeck speed in the same unit. The paper fitted its 1412
dynamometer points (mu over disc rpm, Figure 3) with delta = 1 and gives mu_c, delta_mu,
v_s with standard errors (Table 1; physics.FIT_STANDARD_ERROR).

``fit_stribeck`` is a weighted nonlinear least-squares fit (scipy.optimize.least_squares,
analytic Jacobian, started from the linear least squares in mu_c, delta_mu at a few
trial Stribeck speeds) of the free parameters; the others are fixed. Standard errors and
the covariance are those of curve_fit with relative weights: s^2 (J^T W J)^-1 with
s^2 = sum(w r^2) / (n - k). ``band`` gives the confidence band of the fitted curve by the
delta method. Data a fit cannot use raise UsageError saying what is wrong.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Dict, List, Mapping, Optional, Sequence

import numpy as np

from discbrake7dof.physics import DEFAULT as PAPER, Parameters

from harness import units
from harness.units import Table, read_columns
from harness.errors import UsageError

#: the Stribeck parameters in fit order (the FMU's names, SI: -, -, rad/s, -)
NAMES = ("mu_c", "delta_mu", "omega_s", "delta")
UNITS = {"mu_c": "1", "delta_mu": "1", "omega_s": "rad/s", "delta": "1"}
#: the brake parameter the fit reads besides those it estimates: the friction radius [m] that
#: turns a slip[m/s] column into disc speeds (and the fitted omega_s into a sliding speed)
READS = ("R_E",)
#: bounds of the search: mu_c, delta_mu >= 0 (physics.Parameters.validated), omega_s, delta > 0
_LOWER = {"mu_c": 0.0, "delta_mu": 0.0, "omega_s": 1e-9, "delta": 0.05}
_UPPER = {"mu_c": math.inf, "delta_mu": math.inf, "omega_s": math.inf, "delta": 20.0}


@dataclass
class FrictionData:
    """Measured friction coefficients at slip speeds v [rad/s] (>= 0), with weights."""

    speed: np.ndarray
    mu: np.ndarray
    weight: np.ndarray
    speed_column: str                  #: "rpm" or "slip": how the file gave the speed
    R_E: float                         #: the radius [m] of the brake that turned m/s into rad/s
    source: str = ""


@dataclass
class FrictionFit:
    parameters: Dict[str, float]       #: all four, SI (fixed ones included)
    std_errors: Dict[str, float]       #: free ones; 0.0 for fixed ones
    free: List[str]
    fixed: Dict[str, float]
    covariance: np.ndarray             #: of the free parameters, in `free` order
    n_points: int
    rmse: float                        #: weighted RMS residual [-] (plain RMS without weights)
    r2: float
    residuals: np.ndarray              #: mu_data - mu_fit
    data: FrictionData
    nfev: int = 0
    dof: int = field(init=False)

    def __post_init__(self):
        self.dof = self.n_points - len(self.free)

    def parameter_set(self) -> Dict[str, float]:
        """{name: SI value} friction.ssv carries: the four Stribeck values, and R_E [m] when
        the fitted omega_s depends on it (slip speeds in m/s turned into disc speeds with it)
        or it is not the paper's (the user's radius, which the fit was checked at)."""
        out = {nm: float(self.parameters[nm]) for nm in NAMES}
        if self.data.speed_column == "slip" or self.data.R_E != PAPER.R_E:
            out["R_E"] = float(self.data.R_E)
        return out

    def predict(self, speed) -> np.ndarray:
        return stribeck(np.asarray(speed, dtype=float), self.parameters)

    @property
    def correlation(self) -> np.ndarray:
        """Correlation matrix of the free parameters (`free` order)."""
        d = np.sqrt(np.clip(np.diag(self.covariance), 1e-300, None))
        return self.covariance / np.outer(d, d)

    @property
    def condition_number(self) -> float:
        """Condition number of the correlation matrix: 1 when the data determine each free
        parameter on its own, large when a combination of them is all they determine."""
        return float(np.linalg.cond(self.correlation))

    def warnings(self) -> List[str]:
        """What the data cannot tell: pairs of free parameters the data hardly separate
        (|correlation| > CORRELATED), and a Stribeck exponent below 1 or poorly determined."""
        out = []
        r = self.correlation
        for i in range(len(self.free)):
            for j in range(i + 1, len(self.free)):
                if abs(r[i, j]) > CORRELATED:
                    a, b = self.free[i], self.free[j]
                    how = "sum-like" if r[i, j] < 0 else "difference-like"
                    out.append(f"{a} and {b} are correlated {r[i, j]:+.3f}: these data determine "
                               f"a {how} combination of them far better than each one; measure "
                               "over a wider speed range or fix one with --fix")
        if "delta" in self.free:
            d, se = self.parameters["delta"], self.std_errors["delta"]
            if d < 1.0:
                out.append(f"delta = {d:.4g} < 1: mu then has an infinite slope at zero slip "
                           "(docs/model.md); unless the data demand it, fit with --fix delta=1")
            elif not se <= 0.5 * d:
                out.append(f"delta = {d:.4g} is poorly determined (standard error {se:.3g}, more "
                           "than half its value): consider --fix delta=1")
        return out

    def band(self, speed, level: float = 0.95) -> tuple:
        """(lower, upper) confidence band of the fitted curve at `speed` [rad/s] by the
        delta method: mu +- t * sqrt(g C g^T), g the gradient in the free parameters."""
        from scipy.stats import t as student

        v = np.asarray(speed, dtype=float)
        g = gradient(v, self.parameters, self.free)
        se = np.sqrt(np.maximum(np.einsum("ij,jk,ik->i", g, self.covariance, g), 0.0))
        q = float(student.ppf(0.5 + level / 2.0, max(self.dof, 1)))
        mu = self.predict(v)
        return mu - q * se, mu + q * se


# --------------------------------------------------------------------------- the law

def stribeck(v: np.ndarray, params: Mapping[str, float]) -> np.ndarray:
    """mu at slip speeds v [rad/s] (vectorized physics.stribeck_mu)."""
    s = np.abs(np.asarray(v, dtype=float)) / params["omega_s"]
    return params["mu_c"] + params["delta_mu"] * np.exp(-(s ** params["delta"]))


def gradient(v: np.ndarray, params: Mapping[str, float], names: Sequence[str]) -> np.ndarray:
    """d mu / d parameter at each speed, columns in `names` order (n x len(names))."""
    v = np.abs(np.asarray(v, dtype=float))
    d, vs, dmu = params["delta"], params["omega_s"], params["delta_mu"]
    s = v / vs
    sd = s ** d
    e = np.exp(-sd)
    with np.errstate(divide="ignore", invalid="ignore"):
        logs = np.where(s > 0, np.log(np.where(s > 0, s, 1.0)), 0.0)
    cols = {"mu_c": np.ones_like(v), "delta_mu": e, "omega_s": dmu * e * d * sd / vs,
            "delta": -dmu * e * sd * logs}
    return np.column_stack([cols[n] for n in names])


# --------------------------------------------------------------------------- data

def read_friction_csv(path, p: Parameters) -> FrictionData:
    """mu over slip speed from a CSV: column mu and one of rpm (disc speed, rpm unless the
    header says rad/s) or slip[m/s] (sliding speed at R_E of `p`); optional weight."""
    t = read_columns(path, [("mu",), ("rpm", "slip")], optional=("weight",),
                     bare_units={"rpm": "rpm", "slip": "m/s"},
                     aliases={"disc_speed": "rpm", "slip_speed": "slip"})
    column = "rpm" if t.has("rpm") else "slip"
    speed = t.columns[column]
    if column == "slip":
        speed = np.array([units.rad_s_from_slip(v, p) for v in speed])
    weight = t.columns.get("weight", np.ones(len(t)))
    return check_data(FrictionData(speed, t.columns["mu"], weight, column, p.R_E, str(t.path)),
                      t)


def check_data(data: FrictionData, table: Optional[Table] = None) -> FrictionData:
    """UsageError for data no fit can use: non-finite values, mu <= 0, negative speeds or
    weights."""
    where = f"{data.source}: " if data.source else ""

    def line(i):
        return f"{data.source}, line {table.lines[i]}" if table is not None else f"{where}row {i + 1}"

    for name, arr in (("mu", data.mu), ("speed", data.speed), ("weight", data.weight)):
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            raise UsageError(f"{line(bad[0])}: {name} is not finite ({float(arr[bad[0]])!r})")
    bad = np.flatnonzero(data.mu <= 0)
    if bad.size:
        raise UsageError(f"{line(bad[0])}: mu = {data.mu[bad[0]]:g}: a friction coefficient "
                         "must be > 0")
    bad = np.flatnonzero(data.speed < 0)
    if bad.size:
        raise UsageError(f"{line(bad[0])}: negative speed {data.speed[bad[0]]:g} rad/s: give the "
                         "slip speed's magnitude (the law depends on |v|)")
    bad = np.flatnonzero(data.weight <= 0)
    if bad.size:
        raise UsageError(f"{line(bad[0])}: weight {data.weight[bad[0]]:g} must be > 0 (leave a "
                         "point out rather than weighting it 0)")
    return data


# --------------------------------------------------------------------------- fit

#: |correlation| of two fitted parameters above which the data are said not to separate them
CORRELATED = 0.98

def _linear_start(v, mu, w, vs, delta):
    """mu_c, delta_mu by weighted linear least squares at a given omega_s, delta."""
    e = np.exp(-((v / vs) ** delta))
    A = np.column_stack([np.ones_like(v), e]) * np.sqrt(w)[:, None]
    sol, *_ = np.linalg.lstsq(A, mu * np.sqrt(w), rcond=None)
    return max(float(sol[0]), 0.0), max(float(sol[1]), 1e-6)


def check_drop(data: FrictionData) -> None:
    """UsageError when the data show no Stribeck drop, decided from the data alone (before
    any fit, so that no floating-point path of the fit chooses the message): the law with
    delta_mu >= 0 never rises with speed, so the weighted mean of mu at the lower half of the
    distinct speeds must exceed that at the upper half."""
    v, mu, w = data.speed, data.mu, data.weight
    u = np.unique(v)
    split = u[len(u) // 2]
    low, high = v < split, v >= split
    mu_low = float((w[low] * mu[low]).sum() / w[low].sum())
    mu_high = float((w[high] * mu[high]).sum() / w[high].sum())
    if not mu_low > mu_high:
        src = f"{data.source}: " if data.source else ""
        at = units.rpm_from_rad_s(float(split))
        raise UsageError(f"{src}the data show no Stribeck drop of friction with speed: the mean mu "
                         f"below {at:.4g} rpm ({mu_low:.4g}) is not above the mean mu from there on "
                         f"({mu_high:.4g}), and the law mu_c + delta_mu exp(-(v/omega_s)^delta) can "
                         "only fall with speed")


def fit_stribeck(data: FrictionData, fix: Mapping[str, float] | None = None) -> FrictionFit:
    """Weighted least-squares fit of the free Stribeck parameters (the names not in `fix`)."""
    from scipy.optimize import least_squares

    fix = dict(fix or {})
    for name, value in fix.items():
        if name not in NAMES:
            raise UsageError(f"--fix {name}: not a Stribeck parameter (one of {', '.join(NAMES)})")
        if not (math.isfinite(value) and _LOWER[name] <= value <= _UPPER[name]) or \
                (name in ("omega_s", "delta") and value <= 0):
            raise UsageError(f"--fix {name}={value:g}: outside the law's range "
                             f"({_LOWER[name]:g} .. {_UPPER[name]:g})")
    free = [n for n in NAMES if n not in fix]
    v, mu, w = data.speed, data.mu, data.weight
    n, k = len(mu), len(free)
    src = f"{data.source}: " if data.source else ""
    if k == 0:
        raise UsageError("every Stribeck parameter is fixed: nothing to fit")
    if n <= k:
        raise UsageError(f"{src}{n} points for {k} free parameters ({', '.join(free)}): need at "
                         f"least {k + 1} for a fit with standard errors")
    distinct = np.unique(v).size
    if distinct == 1:
        raise UsageError(f"{src}all {n} points are at the same speed ({v[0]:g} rad/s): the "
                         "Stribeck law needs measurements over a range of speeds")
    if distinct < k:
        raise UsageError(f"{src}only {distinct} distinct speeds for {k} free parameters: they "
                         "cannot all be determined")
    if "delta_mu" not in fix:
        check_drop(data)
    sw = np.sqrt(w)

    def params_of(x):
        out = dict(fix)
        out.update(zip(free, x))
        return out

    def residual(x):
        return (stribeck(v, params_of(x)) - mu) * sw

    def jac(x):
        return gradient(v, params_of(x), free) * sw[:, None]

    lo = [_LOWER[nm] for nm in free]
    hi = [_UPPER[nm] for nm in free]
    vmax = float(v.max())
    best = None
    for frac in (0.05, 0.15, 0.4, 1.0):
        vs0 = fix.get("omega_s", frac * vmax)
        d0 = fix.get("delta", 1.0)
        mc0, dm0 = _linear_start(v, mu, w, vs0, d0)
        start = {"mu_c": fix.get("mu_c", mc0), "delta_mu": fix.get("delta_mu", dm0),
                 "omega_s": vs0, "delta": d0}
        x0 = np.clip([start[nm] for nm in free], [a + 1e-12 for a in lo], hi)
        r = least_squares(residual, x0, jac=jac, bounds=(lo, hi), x_scale="jac", method="trf",
                          xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=2000)
        if best is None or (r.status > 0 and (best.status <= 0 or r.cost < best.cost)):
            best = r
    r = best
    if r.status <= 0:
        raise UsageError(f"{src}the fit did not converge ({r.message}); the data may not follow "
                         "a Stribeck curve (friction falling with speed towards a level)")
    on_bound = [nm for nm, a in zip(free, r.active_mask) if a != 0]
    if on_bound:
        x = dict(zip(free, r.x))
        raise UsageError(f"{src}the fit ends on the bound of {', '.join(on_bound)} ("
                         + ", ".join(f"{nm} = {x[nm]:.4g}" for nm in on_bound)
                         + "): the data show no Stribeck drop of friction with speed that these "
                         "parameters could describe")
    J = r.jac
    JtJ = J.T @ J
    dof = n - k
    s2 = float(2.0 * r.cost / dof)
    cond = np.linalg.cond(JtJ)
    if not np.isfinite(cond) or cond > 1e14:
        raise UsageError(f"{src}the parameters {', '.join(free)} are not determined by these data "
                         "(the fit's Jacobian is singular): are the speeds all far above or below "
                         "the Stribeck speed? Fix some with --fix NAME=VALUE")
    cov = s2 * np.linalg.inv(JtJ)
    params = params_of(r.x)
    params = {nm: float(params[nm]) for nm in NAMES}
    se = {nm: 0.0 for nm in NAMES}
    se.update({nm: float(math.sqrt(max(cov[i, i], 0.0))) for i, nm in enumerate(free)})
    res = mu - stribeck(v, params)
    wsum = float(w.sum())
    ss_res = float((w * res ** 2).sum())
    return FrictionFit(params, se, free, {k_: float(v_) for k_, v_ in fix.items()}, cov, n,
                       math.sqrt(ss_res / wsum), r_squared(mu, res, w), res, data, int(r.nfev))


def r_squared(mu: np.ndarray, res: np.ndarray, w: np.ndarray) -> float:
    """Weighted R² = 1 - sum w res² / sum w (mu - mean_w)² of a fit with residuals res.

    Data without spread (every mu the same, to rounding) have no variance to explain: R² is
    1 if the fit reproduces them to rounding, else 0. "To rounding" is a sum of squares at
    most that of deviations of 64 ulp of the largest |mu|: the weighted mean of equal values is
    itself off by an ulp or so, which made the same constant data give R² = 1, 0 or -3 by the
    value of mu alone."""
    wsum = float(w.sum())
    mean = float((w * mu).sum() / wsum)
    ss_tot = float((w * (mu - mean) ** 2).sum())
    ss_res = float((w * res ** 2).sum())
    rounding = wsum * (64.0 * np.finfo(float).eps * float(np.abs(mu).max())) ** 2
    if ss_tot > rounding:
        return 1.0 - ss_res / ss_tot
    return 1.0 if ss_res <= rounding else 0.0


def check_set(overrides: Sequence[tuple]) -> None:
    """UsageError for a --set NAME=VALUE the fit would drop or replace: a Stribeck parameter
    (the fit estimates it: --fix NAME=VALUE holds it) or a parameter the fit does not read
    (all but READS)."""
    for name, _ in overrides or ():
        if name in NAMES:
            raise UsageError(f"--set {name}: fit-friction estimates {name} from the data, so the "
                             f"value would be replaced by the fitted one; to hold {name} at a "
                             f"value, give --fix {name}=VALUE")
        if name not in READS:
            raise UsageError(f"--set {name}: fit-friction does not use {name}; it estimates "
                             f"{', '.join(NAMES)} and reads only {', '.join(READS)} (to turn "
                             f"slip[m/s] into a disc speed). Give {name} to the verb that uses "
                             f"the fit: --parameters friction.ssv --set {name}=VALUE")


def check_fix(fix: Mapping[str, float], p: Parameters) -> None:
    """UsageError for a --fix value outside what a disc brake can have, before any fit: each
    value by its plausible range (harness.units.check_parameter: mu in percent, ...), then
    the brake p with the fixed values by the physics checks that do not involve the free
    parameters (harness.analysis.plausibility: omega_s in rpm given as rad/s, ...). Nothing
    unless the name is a Stribeck parameter; --allow-implausible lets the values through."""
    from harness.analysis import plausibility

    for name, value in fix.items():
        if name not in NAMES:
            raise UsageError(f"--fix {name}: not a Stribeck parameter (one of {', '.join(NAMES)})")
        units.check_parameter(name, value, f"--fix {name}")
    label = "--fix " + " ".join(f"{n}={v:g}" for n, v in fix.items())
    free = [n for n in NAMES if n not in fix]
    plausibility.check(p.with_values(**fix), label, unknown=free)


def parse_fix(items: Sequence[tuple]) -> dict:
    """{name: value} of --fix NAME=VALUE (SI values, omega_s in rad/s)."""
    out = {}
    for name, value in items or ():
        if name in out:
            raise UsageError(f"--fix {name} is given twice")
        out[name] = float(value)
    return out


def sample_paper_curve(n: int = 1412, noise: float = 0.0, seed: int = 0, max_rpm: float = 400.0,
                       *, p: Parameters) -> FrictionData:
    """n points on the Stribeck curve of parameter set p (default: the paper's Table 1) at
    disc speeds uniform over 0..max_rpm (a stop at constant deceleration, as in Figure 3),
    with Gaussian noise of standard deviation `noise` added to mu."""
    rng = np.random.default_rng(seed)
    rpm = np.sort(rng.uniform(0.0, max_rpm, n))
    v = rpm * units.rad_s_from_rpm(1.0)
    mu = stribeck(v, {nm: getattr(p, nm) for nm in NAMES}) + noise * rng.standard_normal(n)
    return FrictionData(v, mu, np.ones(n), "rpm", p.R_E, "")
