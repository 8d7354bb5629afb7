"""Calibration of the brake's parameters from noise observations (issue 12, part 2).

An observation is an operating point (line pressure or clamp force, vehicle or disc speed)
and whether the brake squealed there, optionally with the squeal's frequency. The
linearized model predicts squeal where its equilibrium is unstable (two or more
eigenvalues with a positive real part, harness.analysis.boundary.critical_force). For
each observation i the **margin** is its distance from that boundary as a relative force

    m_i = (F_i - F_crit(rpm_i)) / F_crit(rpm_i)        (> 0: unstable, predicted noise)

(-1 where no force makes the point unstable). With s_i = +1 for noise and -1 for quiet,
an observation is matched when s_i m_i > 0. ``calibrate`` looks for values of the free
parameters inside their bounds that match every observation with the largest worst
margin: max_theta min_i s_i m_i(theta) (scan, then Brent on one parameter or SLSQP on
several). If no set matches every observation, it keeps the largest set of matched
observations that one parameter set can satisfy and names the others: each one no
parameter set inside the bounds can match on its own, and the ones that conflict with
the rest. With one free parameter the feasible interval(s) come from the margins' sign
changes on the scan, refined by brentq.

Frequencies: the model's unstable mode is its in-phase tangential lining/caliper mode
(about 78 Hz with the paper's parameters). Where noisy observations give a frequency,
the free parameters are moved (keeping at least half the verdict margin) to bring that
mode's frequency as close as they can; the closest frequency reachable inside the bounds
is reported. A kHz squeal (the paper's 11.1 kHz) is a mode this lumped model does not
have: it predicts where instability begins, not the squeal's frequency.

Units: F [N], pressure [Pa], disc speed [rpm], growth rate [1/s], frequency [Hz].
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import lru_cache
from typing import Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from discbrake7dof.physics import Parameters

from harness import units
from harness.analysis import boundary, linear
from harness.units import read_columns
from harness.errors import UsageError
from harness.operating_point import PARAMETER_NAMES
from harness.paper import ROLLING_RADIUS

#: what the verb and calibration.json say about frequencies
NOTE = ("The lumped 7-DOF model predicts where in pressure and speed the brake's equilibrium "
        "turns unstable, not the squeal's frequency: its unstable mode is the in-phase "
        "tangential lining/caliper mode near 78 Hz with the paper's parameters, while the "
        "paper's dynamometer squeal was at 11.1 kHz. A frequency observation is matched only as "
        "far as the free parameters can move that mode inside their bounds (see "
        "closest_frequency).")
#: default relative tolerance of a frequency match
FREQUENCY_TOLERANCE = 0.05
#: points of the scan of one free parameter
SCAN_POINTS = 41


# --------------------------------------------------------------------------- observations

@dataclass
class Observation:
    """One observation: F [N] or pressure [Pa] (F = pressure * A_piston), disc speed [rpm]."""

    line: int
    rpm: float
    noise: bool
    force: Optional[float] = None
    pressure: Optional[float] = None
    frequency: float = math.nan            #: observed squeal frequency [Hz] (nan: none given)
    inputs: Dict[str, float] = field(default_factory=dict)   #: the columns as written

    def F(self, p: Parameters) -> float:
        return self.force if self.force is not None else units.force_from_pressure(self.pressure, p)

    @property
    def sign(self) -> int:
        return 1 if self.noise else -1

    @property
    def has_frequency(self) -> bool:
        return math.isfinite(self.frequency)

    def label(self) -> str:
        load = (f"{units.mpa_from_pa(self.pressure):g} MPa" if self.pressure is not None
                else f"{self.force:g} N")
        return f"line {self.line}: {load}, {self.rpm:.4g} rpm, {'noise' if self.noise else 'quiet'}"


def read_observations(path, rolling_radius: float = ROLLING_RADIUS) -> List[Observation]:
    """Observations from a CSV: pressure[MPa] or force[N]; speed[km/h] or rpm; noise (1/0);
    optional frequency[Hz] (blank where none was measured)."""
    t = read_columns(path, [("pressure", "force"), ("speed", "rpm"), ("noise",)],
                     optional=("frequency",), blank_ok=("frequency",),
                     bare_units={"rpm": "rpm"}, boolean=("noise",),
                     aliases={"brake_pressure": "pressure", "disc_speed": "rpm",
                              "clamp_force": "force"})
    raw = {}  # the values as written, for the report
    for name, col in t.columns.items():
        factor = units.column_factor(name, t.units[name]) if name in units.COLUMNS else 1.0
        raw[t.headers[name]] = col / factor
    out = []
    for i in range(len(t)):
        line = int(t.lines[i])
        noise = t.columns["noise"][i]
        if noise not in (0.0, 1.0):
            raise UsageError(f"{t.path}, line {line}: noise must be 1 (squeal) or 0 (quiet), "
                             f"got {noise:g}")
        load = t.columns["pressure" if t.has("pressure") else "force"][i]
        if load < 0:
            raise UsageError(f"{t.path}, line {line}: {'pressure' if t.has('pressure') else 'force'}"
                             f" must be >= 0, got {load:g} (SI)")
        if t.has("rpm"):
            rpm = units.rpm_from_rad_s(t.columns["rpm"][i])
        else:
            rpm = units.rpm_from_kmh(t.columns["speed"][i] / units.KMH, rolling_radius)
        freq = t.columns["frequency"][i] if t.has("frequency") else math.nan
        if math.isfinite(freq):
            if freq <= 0:
                raise UsageError(f"{t.path}, line {line}: frequency must be > 0 Hz, got {freq:g}")
            if not noise:
                raise UsageError(f"{t.path}, line {line}: a frequency is given for a quiet "
                                 "observation (noise = 0): a frequency belongs to a squeal")
        out.append(Observation(line, rpm, bool(noise),
                               force=load if t.has("force") else None,
                               pressure=load if t.has("pressure") else None, frequency=freq,
                               inputs={h: (int(col[i]) if h == t.headers["noise"] else float(col[i]))
                                       for h, col in raw.items()}))
    return out


def observations_from_findings(findings, rolling_radius: float = ROLLING_RADIUS) -> List[Observation]:
    """Observations from harness.paper.DYNAMOMETER_DRAGS (speed km/h, pressure Pa, squeal)."""
    return [Observation(i + 1, units.rpm_from_kmh(f.speed_kmh, rolling_radius), bool(f.squeal),
                        pressure=float(f.pressure),
                        inputs={"pressure[MPa]": units.mpa_from_pa(f.pressure),
                                "speed[km/h]": f.speed_kmh, "noise": float(f.squeal)})
            for i, f in enumerate(findings)]


# --------------------------------------------------------------------------- predictions

@lru_cache(maxsize=65536)
def _critical(rpm: float, key: tuple) -> float:
    # A_piston does not enter the Jacobian: the key leaves it out (see _key)
    return boundary.critical_force(rpm, 2, p=Parameters(*key))


def _key(p: Parameters) -> tuple:
    return tuple(replace(p, A_piston=1.0).as_dict().values())


def critical_force(rpm: float, p: Parameters) -> float:
    """boundary.critical_force(rpm, level=2, p), cached per parameter set."""
    return _critical(float(rpm), _key(p))


def relative_margin(F: float, F_crit: float) -> float:
    """(F - F_crit) / F_crit; -1 where no force is unstable (F_crit = inf), +inf where every
    force is (F_crit = 0)."""
    if math.isinf(F_crit):
        return -1.0
    if F_crit <= 0.0:
        return math.inf
    return (F - F_crit) / F_crit


@dataclass
class Prediction:
    F: float
    rpm: float
    critical_force: float
    margin: float
    predicted_noise: bool
    growth_rate: float
    frequency: float
    n_unstable: int


def margins(p: Parameters, obs: Sequence[Observation]) -> np.ndarray:
    """Signed margins s_i m_i (> 0: the observation is matched)."""
    return np.array([o.sign * relative_margin(o.F(p), critical_force(o.rpm, p)) for o in obs])


def predict(p: Parameters, o: Observation) -> Prediction:
    F = o.F(p)
    fc = critical_force(o.rpm, p)
    m = relative_margin(F, fc)
    s = linear.spectrum(F, o.rpm, p)
    return Prediction(F, o.rpm, fc, m, m > 0, s.growth_rate, s.frequency, s.n_unstable)


def frequencies(p: Parameters, obs: Sequence[Observation]) -> np.ndarray:
    """Frequency [Hz] of the least-stable mode at each observation."""
    return np.array([linear.spectrum(o.F(p), o.rpm, p).frequency for o in obs])


# --------------------------------------------------------------------------- search space

@dataclass
class Space:
    """The free parameters, their bounds and the base parameter set."""

    names: Tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    base: Parameters

    def params(self, x) -> Parameters:
        """Parameters at normalized coordinates x in [0, 1]^k."""
        v = self.lower + np.clip(np.asarray(x, dtype=float), 0.0, 1.0) * (self.upper - self.lower)
        return self.base.with_values(**{n: float(a) for n, a in zip(self.names, v)})

    def values(self, x) -> Dict[str, float]:
        p = self.params(x)
        return {n: float(getattr(p, n)) for n in self.names}

    def x_of(self, values: Mapping[str, float]) -> np.ndarray:
        return np.array([(values[n] - lo) / (hi - lo)
                         for n, lo, hi in zip(self.names, self.lower, self.upper)])


def parse_free(text: str) -> Tuple[str, ...]:
    names = tuple(s.strip() for s in text.split(",") if s.strip())
    if not names:
        raise UsageError("--free: give at least one parameter name, e.g. --free A_piston")
    for n in names:
        if n not in PARAMETER_NAMES:
            raise UsageError(f"--free {n}: not a physics parameter of the FMU (one of "
                             f"{', '.join(PARAMETER_NAMES)})")
    dup = [n for n in names if names.count(n) > 1]
    if dup:
        raise UsageError(f"--free: {dup[0]} is given twice")
    return names


def parse_bounds(items: Sequence[str]) -> Dict[str, Tuple[float, float]]:
    """{name: (lo, hi)} from --bounds NAME=LO:HI (SI)."""
    out = {}
    for text in items or ():
        name, sep, rng = text.partition("=")
        lo_s, sep2, hi_s = rng.partition(":")
        name = name.strip()
        if not sep or not sep2 or not name:
            raise UsageError(f"--bounds {text!r}: expected NAME=LO:HI, e.g. --bounds k2=5e5:1e6")
        try:
            lo, hi = float(lo_s), float(hi_s)
        except ValueError:
            raise UsageError(f"--bounds {text!r}: LO and HI must be numbers (SI)") from None
        if not (math.isfinite(lo) and math.isfinite(hi)) or lo >= hi:
            raise UsageError(f"--bounds {name}: need finite LO < HI, got {lo:g}:{hi:g}")
        if name in out:
            raise UsageError(f"--bounds {name} is given twice")
        for end in (lo, hi):  # A_piston=3.6:4.0 is cm2 typed as m2: refused, not searched
            units.check_parameter(name, end, f"--bounds {name}")
        out[name] = (lo, hi)
    return out


def make_space(free: Sequence[str], bounds: Mapping[str, Tuple[float, float]],
               base: Parameters) -> Space:
    """Bounds of each free parameter: --bounds, else x0.5 .. x2 of its base value."""
    extra = [n for n in bounds if n not in free]
    if extra:
        raise UsageError(f"--bounds {extra[0]}: not a free parameter (--free {','.join(free)})")
    lo, hi = [], []
    for n in free:
        if n in bounds:
            a, b = bounds[n]
        else:
            v = float(getattr(base, n))
            if v <= 0:
                raise UsageError(f"--free {n}: its value is {v:g}, so x0.5..x2 is no range: give "
                                 f"--bounds {n}=LO:HI")
            a, b = 0.5 * v, 2.0 * v
        for end in (a, b):
            try:
                base.with_values(**{n: end}).validated()
            except ValueError as exc:
                raise UsageError(f"--bounds {n}={a:g}:{b:g}: {exc}") from None
        lo.append(a)
        hi.append(b)
    return Space(tuple(free), np.array(lo), np.array(hi), base)


# --------------------------------------------------------------------------- the search

@dataclass
class Calibration:
    space: Space
    observations: List[Observation]
    values: Dict[str, float]                  #: calibrated free parameters
    parameters: Parameters                    #: the full calibrated set
    predictions: List[Prediction]
    verdict_matched: List[bool]
    frequency_matched: List[Optional[bool]]   #: None where no frequency was observed
    closest_frequency: List[Optional[dict]]   #: {"frequency", "parameters"} per frequency obs
    impossible: List[int]                     #: indices no set inside the bounds matches alone
    conflicting: List[int]                    #: matchable alone, not together with the rest
    worst_margin: float                       #: min_i s_i m_i over the matched subset
    feasible: Optional[Dict[str, List[List[float]]]] = None   #: one free parameter only
    frequency_tolerance: float = FREQUENCY_TOLERANCE
    #: the calibrated brake's findings of the checks of the brake as a whole at the
    #: observations' points (harness.analysis.plausibility): with findings it is no brake
    #: that can be built, whatever it matches
    findings: List = field(default_factory=list)

    @property
    def matched(self) -> List[bool]:
        return [v and (f is None or f) for v, f in zip(self.verdict_matched, self.frequency_matched)]

    @property
    def n_matched(self) -> int:
        return int(sum(self.matched))


def _grid(k: int, seed: int = 0) -> np.ndarray:
    """Normalized start points for k free parameters (a full grid up to k = 3)."""
    if k == 1:
        return np.linspace(0.0, 1.0, SCAN_POINTS)[:, None]
    m = {2: 7, 3: 4}.get(k)
    if m:
        axes = np.meshgrid(*[np.linspace(0.0, 1.0, m)] * k, indexing="ij")
        return np.column_stack([a.ravel() for a in axes])
    corners = np.array(np.meshgrid(*[[0.0, 1.0]] * k, indexing="ij")).reshape(k, -1).T
    if len(corners) > 64:
        corners = corners[np.random.default_rng(seed).choice(len(corners), 64, replace=False)]
    rnd = np.random.default_rng(seed).uniform(0.0, 1.0, (32, k))
    return np.vstack([corners, np.full((1, k), 0.5), rnd])


def _scan_1d(space: Space, obs, S: np.ndarray, xs: np.ndarray):
    """Breakpoints of every observation's signed margin on [0, 1] (brentq on sign changes)."""
    from scipy.optimize import brentq

    points = []
    for i, o in enumerate(obs):
        col = S[:, i]
        for j in range(len(xs) - 1):
            a, b = col[j], col[j + 1]
            if (a > 0) != (b > 0) and math.isfinite(a) and math.isfinite(b):
                f = lambda x: float(margins(space.params([x]), [o])[0])
                points.append(float(brentq(f, xs[j], xs[j + 1], xtol=1e-12, rtol=1e-12)))
    return sorted(set(points))


def _maximin_1d(space, obs, subset, a, b):
    """x in [a, b] maximizing min_{i in subset} s_i m_i (bounded Brent on a unimodal min)."""
    from scipy.optimize import minimize_scalar

    sub = [obs[i] for i in subset]
    f = lambda x: -float(np.min(margins(space.params([x]), sub)))
    if b - a < 1e-12:
        return a, -f(a)
    r = minimize_scalar(f, bounds=(a, b), method="bounded", options={"xatol": 1e-10})
    cands = [(float(r.x), -float(r.fun)), (a, -f(a)), (b, -f(b))]
    return max(cands, key=lambda c: c[1])


def _slsqp(fun_obj, fun_cons, x0, k):
    from scipy.optimize import minimize

    try:
        r = minimize(fun_obj, x0, method="SLSQP", bounds=[(0.0, 1.0)] * k + [(None, None)] * (len(x0) - k),
                     constraints=[{"type": "ineq", "fun": fun_cons}],
                     options={"maxiter": 60, "ftol": 1e-10, "eps": 1e-6})
        return r.x
    except (ValueError, np.linalg.LinAlgError):  # a degenerate step: keep the start
        return x0


def calibrate(obs: Sequence[Observation], space: Space,
              frequency_tolerance: float = FREQUENCY_TOLERANCE) -> Calibration:
    """Free parameters that match the observations' verdicts with the largest worst margin,
    then their frequencies as far as the bounds allow (see the module docstring)."""
    obs = list(obs)
    if not obs:
        raise UsageError("no observations")
    k = len(space.names)
    n = len(obs)
    xs = _grid(k)
    S = np.array([margins(space.params(x), obs) for x in xs])     # (points, observations)
    best_alone = S.max(axis=0)
    feasible = None

    if k == 1:
        grid1 = xs[:, 0]
        cuts = [0.0] + [c for c in _scan_1d(space, obs, S, grid1) if 0.0 < c < 1.0] + [1.0]
        segments = []
        for a, b in zip(cuts, cuts[1:]):
            if b <= a:
                continue
            m = margins(space.params([0.5 * (a + b)]), obs)
            segments.append((a, b, m > 0))
        # per observation: can any value in the bounds match it?
        for i in range(n):
            if best_alone[i] <= 0 and any(seg[2][i] for seg in segments):
                best_alone[i] = 1.0
        top = max(int(seg[2].sum()) for seg in segments)
        # merge adjacent segments with the same matched set; feasible = all matched
        merged = []
        for a, b, ok in segments:
            if merged and np.array_equal(merged[-1][2], ok) and math.isclose(merged[-1][1], a):
                merged[-1] = (merged[-1][0], b, ok)
            else:
                merged.append((a, b, ok))
        name = space.names[0]
        lo, hi = space.lower[0], space.upper[0]
        feasible = {name: [[float(lo + a * (hi - lo)), float(lo + b * (hi - lo))]
                           for a, b, ok in merged if ok.all()]}
        best = None
        for a, b, ok in merged:
            if int(ok.sum()) != top:
                continue
            subset = [i for i in range(n) if ok[i]] or list(range(n))
            x, t = _maximin_1d(space, obs, subset, a, b)
            if best is None or t > best[1]:
                best = (np.array([x]), t, subset)
        x_best, t_best, subset = best
    else:
        cache = {}

        def sm(x, idx):
            key = (tuple(np.round(x[:k], 12)), tuple(idx))
            if key not in cache:
                cache[key] = margins(space.params(x[:k]), [obs[i] for i in idx])
            return cache[key]

        def maximin(idx, x0):
            """SLSQP on (x, t): max t subject to s_i m_i(x) >= t for i in idx."""
            t0 = float(np.min(sm(np.asarray(x0), idx)))
            if not math.isfinite(t0):  # an infinite margin (F_crit = 0): nothing to climb
                return np.asarray(x0, dtype=float), t0
            z = _slsqp(lambda z: -z[k], lambda z: sm(z, idx) - z[k], np.append(x0, t0), k)
            x = np.clip(z[:k], 0.0, 1.0)
            t = float(np.min(sm(x, idx)))
            return (x, t) if t >= t0 else (np.asarray(x0, dtype=float), t0)

        everyone = list(range(n))
        # 1. the largest worst margin over all observations, from the best scan points
        #    (t may start negative: the search walks into the region where all match)
        order = np.argsort(-S.min(axis=1))[:3]
        x_best, t_best = max((maximin(everyone, xs[j]) for j in order), key=lambda r: r[1])
        subset = everyone
        if t_best <= 0:
            # 2. no set matches all: keep the largest set of observations one scan point
            #    matches, and the largest worst margin over that set
            counts = (S > 0).sum(axis=1)
            top = int(counts.max())

            def worst(j):
                ok = S[j] > 0
                return float(S[j][ok].min()) if ok.any() else float(S[j].max())
            j0 = max(np.flatnonzero(counts == top), key=worst)
            subset = [i for i in range(n) if S[j0, i] > 0] or everyone
            xb, tb = maximin(subset, xs[j0])
            if int((margins(space.params(xb), obs) > 0).sum()) > int(
                    (margins(space.params(x_best), obs) > 0).sum()):
                x_best, t_best = xb, tb
            else:
                subset = everyone
        # can an observation the best subset misses be matched alone anywhere?
        for i in range(n):
            if best_alone[i] <= 0:
                j = int(np.argmax(S[:, i]))
                # clipped: where F_crit = 0 the margin is infinite, and finite differences of
                # inf are NaN (|margin| <= 1e6 keeps every meaningful margin as it is)
                f = lambda z: -min(max(float(margins(space.params(z), [obs[i]])[0]), -1e6), 1e6)
                if not math.isfinite(best_alone[i]):
                    # an infinite margin at the best scan point (F_crit = 0: unstable at rest,
                    # e.g. no damping): there is no slope to follow, and L-BFGS-B's finite
                    # differences of inf stepped to NaN parameters (a LinAlgError)
                    continue
                from scipy.optimize import minimize
                r = minimize(f, xs[j], method="L-BFGS-B", bounds=[(0.0, 1.0)] * k,
                             options={"maxiter": 40, "eps": 1e-6})
                best_alone[i] = max(best_alone[i], -float(r.fun))

    # ---------------------------------------------------------------- frequencies
    fobs = [i for i in range(n) if obs[i].has_frequency]
    if fobs and t_best > 0:
        target = np.array([obs[i].frequency for i in fobs])
        fo = [obs[i] for i in fobs]
        sub = [obs[i] for i in subset]

        def objective(x):
            return float(np.sum(((frequencies(space.params(x), fo) - target) / target) ** 2))

        # start from the best of x_best and the scan points that keep half the margin
        ok = [x for x, row in zip(xs, S) if np.min(row[subset]) >= 0.5 * t_best]
        x0 = min([x_best] + ok, key=objective)
        x_f = _slsqp(objective, lambda x: margins(space.params(x), sub) - 0.5 * t_best,
                     np.array(x0, dtype=float), k)
        x_f = np.clip(x_f[:k], 0.0, 1.0)
        if (objective(x_f) < objective(x_best)
                and np.min(margins(space.params(x_f), sub)) >= 0.5 * t_best * (1 - 1e-6)):
            x_best = x_f
            t_best = float(np.min(margins(space.params(x_best), sub)))

    p_best = space.params(x_best)
    preds = [predict(p_best, o) for o in obs]
    vm = [bool(o.sign * pr.margin > 0) for o, pr in zip(obs, preds)]
    fm: List[Optional[bool]] = [None] * n
    closest: List[Optional[dict]] = [None] * n
    if fobs:
        # the frequency of the unstable mode: only where that observation is unstable
        cands = [x for x in xs] + [x_best]
        fo = [obs[i] for i in fobs]
        F = np.array([frequencies(space.params(x), fo) for x in cands])
        U = np.array([margins(space.params(x), fo) for x in cands]) > 0
        for c, i in enumerate(fobs):
            err = np.where(U[:, c], np.abs(F[:, c] - obs[i].frequency), np.inf)
            j = int(np.argmin(err))
            if np.isfinite(err[j]):
                closest[i] = {"frequency": float(F[j, c]), "parameters": space.values(cands[j]),
                              "relative_error": float(err[j] / obs[i].frequency),
                              "all_verdicts_matched": bool(
                                  np.all(margins(space.params(cands[j]), obs) > 0))}
            else:
                closest[i] = {"frequency": None, "parameters": None, "relative_error": None,
                              "why": "no parameter set inside the bounds makes it unstable"}
            fm[i] = bool(abs(preds[i].frequency - obs[i].frequency)
                         <= frequency_tolerance * obs[i].frequency)
    impossible = [i for i in range(n) if best_alone[i] <= 0]
    conflicting = [i for i in range(n) if not vm[i] and i not in impossible]
    return Calibration(space, obs, space.values(x_best), p_best, preds, vm, fm, closest,
                       impossible, conflicting, float(t_best), feasible, frequency_tolerance,
                       proposal_findings(p_best, obs))


def proposal_findings(p: Parameters, obs: Sequence[Observation]) -> list:
    """The plausibility findings (harness.analysis.plausibility) of a calibrated brake at the
    observations' clamp forces and speeds; no unit slip is named (the search typed no unit)."""
    from harness.analysis import plausibility

    return [replace(f, slip="") for f in
            plausibility.findings(p, forces=[o.F(p) for o in obs],
                                  speeds_rpm=[o.rpm for o in obs])]


def describe(cal: Calibration) -> List[str]:
    """Lines of the verb's report."""
    out = []
    for o, pr, vm, fm, cl in zip(cal.observations, cal.predictions, cal.verdict_matched,
                                 cal.frequency_matched, cal.closest_frequency):
        freq = ""
        if o.has_frequency:
            reach = (f"closest unstable-mode frequency inside the bounds {cl['frequency']:.4g} Hz"
                     if cl["frequency"] is not None else cl["why"])
            freq = (f"; observed {o.frequency:g} Hz, model {pr.frequency:.4g} Hz "
                    f"({'matched' if fm else 'not matched'}; {reach})")
        fc = (f"F_crit = {pr.critical_force:.1f} N, margin {pr.margin:+.4f}"
              if math.isfinite(pr.critical_force) and pr.critical_force > 0
              and math.isfinite(pr.margin) else _no_critical_force(pr.critical_force))
        out.append(f"  {o.label()}: predicted {'noise' if pr.predicted_noise else 'quiet'} "
                   f"(F = {pr.F:.1f} N, {fc}, growth rate {pr.growth_rate:+.4g} 1/s, "
                   f"{pr.frequency:.4g} Hz) {'ok' if vm else 'MISMATCH'}{freq}")
    for i in cal.impossible:
        out.append(f"  no parameter set inside the bounds matches {cal.observations[i].label()}")
    for i in cal.conflicting:
        out.append(f"  {cal.observations[i].label()} can be matched alone, but not together "
                   "with the others")
    return out


def _no_critical_force(F_crit: float) -> str:
    """What is the case when there is no finite critical force > 0 (no margin to give)."""
    from harness.analysis.braking import critical_force_words

    return critical_force_words(F_crit, label="critical force, so no margin")


# --------------------------------------------------------------------------- what the data cannot tell

#: a direction of the free parameters whose singular value is below this fraction of the
#: largest changes no margin noticeably: the observations do not determine it
UNDETERMINED = 1e-3
#: relative distance to a bound below which a calibrated value "ends at the bound"
AT_BOUND = 1e-3


def identifiability(cal: "Calibration", rel_step: float = 1e-4) -> dict:
    """What the observations determine of the free parameters at the calibrated set.

    J[i, k] = d(s_i m_i) / d ln p_k (central differences of the signed margins, the quantity
    the calibration maximizes the minimum of); its singular values give the condition number
    and its right singular vectors the combinations the observations fix or leave open: when
    every margin depends on A_piston * delta_mu only (noise verdicts alone), ln A_piston +
    ln delta_mu is fixed and ln A_piston - ln delta_mu is not. Returns {"names",
    "condition_number", "correlation" (of the linearized least-squares problem),
    "at_bounds", "undetermined", "warnings"}.
    """
    names = list(cal.space.names)
    base = cal.parameters
    at_bounds = [n for n, lo, hi in zip(names, cal.space.lower, cal.space.upper)
                 if min(abs(cal.values[n] - lo), abs(hi - cal.values[n])) <= AT_BOUND * (hi - lo)]
    warnings = [f"{n} = {cal.values[n]:.6g} ends at a bound of its search range: widen --bounds "
                f"{n}=LO:HI, the observations may want a value beyond it" for n in at_bounds]
    out = {"names": names, "condition_number": 1.0, "correlation": [[1.0]] if names else [],
           "at_bounds": at_bounds, "undetermined": [], "warnings": warnings}
    if len(names) < 2:
        return out
    cols = []
    for n in names:
        v = float(getattr(base, n))
        h = rel_step * abs(v) if v != 0 else rel_step
        up = margins(base.with_values(**{n: v + h}), cal.observations)
        dn = margins(base.with_values(**{n: v - h}), cal.observations)
        cols.append((up - dn) / (2.0 * h) * (v if v != 0 else 1.0))  # per ln p
    J = np.column_stack(cols)
    J = np.where(np.isfinite(J), J, 0.0)
    sv = np.linalg.svd(J, compute_uv=True)
    U, S, Vt = sv
    # fewer observations than free parameters: svd returns only min(n, k) singular values;
    # the directions of Vt beyond them change no margin at all (singular value 0)
    S = np.concatenate([S, np.zeros(len(names) - S.size)])
    top = float(S[0]) if S.size else 0.0
    # a singular value within round-off of 0 (numpy's rank tolerance, max(n, k) eps top) is
    # 0: an exactly undetermined direction gives inf on every machine, not 1e17 on one BLAS
    # and inf on another
    S = np.where(S <= max(J.shape) * np.finfo(float).eps * top, 0.0, S)
    cond = math.inf if top == 0 or S[-1] == 0 else float(top / S[-1])
    out["condition_number"] = cond
    JtJ = J.T @ J
    d = np.sqrt(np.clip(np.diag(JtJ), 1e-300, None))
    try:
        inv = np.linalg.pinv(JtJ)
        di = np.sqrt(np.clip(np.diag(inv), 1e-300, None))
        out["correlation"] = (inv / np.outer(di, di)).tolist()
    except np.linalg.LinAlgError:
        out["correlation"] = (JtJ / np.outer(d, d)).tolist()
    for s, v in zip(S, Vt):
        if top > 0 and s > UNDETERMINED * top:
            continue
        v = v / v[int(np.argmax(np.abs(v)))]
        change = " and ".join(f"{n} x{math.exp(0.1 * c):.3f}" for n, c in zip(names, v) if abs(c) > 1e-6)
        fixed = [row for row, s2 in zip(Vt, S) if s2 > UNDETERMINED * top]
        text = f"the observations do not tell apart the changes along {change} (every margin "
        text += "stays the same)"
        if len(fixed) == 1:
            w = fixed[0] / fixed[0][int(np.argmax(np.abs(fixed[0])))]  # largest exponent +1
            combo = " * ".join(f"{n}^{c:.3g}" if abs(c - 1) > 1e-3 else n
                               for n, c in zip(names, w) if abs(c) > 1e-3)
            text += f": only the combination {combo} is determined"
        out["undetermined"].append(text)
        warnings.append(text)
    return out
