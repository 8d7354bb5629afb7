"""Design sensitivities: which parameter moves the least stable eigenvalue and the boundary.

Everything here is first order and analytic (issue 17, item 2):

* **the Jacobian's parameter derivative** dA/d ln p (``jacobian_derivative``), exact, from the
  structure of physics.mass_damping_stiffness: A = [[0, I], [-M^-1 K, -M^-1 C]] with K and C
  linear in every stiffness and damper (dK/dk_j is K of a brake with k_j = 1 and every other
  spring and damper 0), the mass rows scaling as 1/m, and the friction slope n
  (physics.negative_damping, n = F dmu/dv / R_E, folded into C[0][0] and C[1][1]) entering
  A[7][7] and A[8][8] as n/m1 and n/m2 with dn/d ln p in closed form for delta_mu, omega_s,
  delta, R_E, the clamp force F and the disc speed Omega. mu_c and A_piston do not enter A
  at a given clamp force (A_piston enters through F = P A_piston when the load is a pressure);
* **the eigenvalue derivative** from the left and right eigenvectors,
  d lambda = w^H dA v / (w^H v) (``eigenvalue_derivative``; scipy.linalg.eig with left=True);
* **the critical values** by the implicit function theorem on g = Re lambda_c = 0 at the
  boundary (lambda_c the eigenvalue that crosses, the level-th largest real part of
  harness.analysis.boundary.ordered_real_part): d ln F_crit/d ln p = -(dg/d ln p)/(dg/d ln F) at
  (boundary.critical_force(rpm), rpm), d ln v_crit/d ln p = -(dg/d ln p)/(dg/d ln Omega) at
  (F, boundary.critical_speed(F)).

Results are derivatives per logarithm of the parameter: d Re lambda/d ln p [1/s] (the change
of the growth rate for a 100 % change, to first order) and elasticities d ln X/d ln p
(% per %). A critical value that is 0 or inf (boundary's convention) has no elasticity (nan).

Units: F [N], rpm, growth rate [1/s].
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Dict, List, Optional, Sequence

import numpy as np

from discbrake7dof import physics
from discbrake7dof.physics import RPM, Parameters

from harness.analysis import boundary
from harness.errors import UsageError

#: every physics parameter of the FMU (the names the sensitivities are given for)
NAMES = tuple(f.name for f in fields(Parameters))
_SPRINGS = ("k1", "k2", "k3", "k4", "k5", "k6", "c1", "c2", "c3", "c4", "c5", "c6")
#: the rows of A (i + 7) whose mass is each mass parameter (M = m1, m2, mc, m1, m2, mc, md)
_MASS_ROWS = {"m1": (0, 3), "m2": (1, 4), "mc": (2, 5), "md": (6,)}
#: what the friction slope n depends on besides the brake's springs
_FRICTION = ("delta_mu", "omega_s", "delta", "R_E")
#: the operating variables g may be differentiated by
LOAD = "F"
SPEED = "Omega"


# --------------------------------------------------------------------------- dA / d ln p

def _state_matrix(M, C, K) -> np.ndarray:
    A = np.zeros((14, 14))
    A[:7, 7:] = np.eye(7)
    Minv = 1.0 / np.asarray(M, dtype=float)
    A[7:, :7] = -Minv[:, None] * np.asarray(K, dtype=float)
    A[7:, 7:] = -Minv[:, None] * np.asarray(C, dtype=float)
    return A


def friction_slope_derivative(F: float, Omega: float, p: Parameters, name: str) -> float:
    """d n / d ln x of the friction slope n = physics.negative_damping [N.s/m] for x one of
    delta_mu, omega_s, delta, R_E, "F" (clamp force) or "Omega" (disc speed).

    n = F delta_mu delta s^(delta-1) exp(-s^delta) / (omega_s R_E), s = |Omega|/omega_s."""
    n = physics.negative_damping(F, Omega, p)
    s = abs(Omega) / p.omega_s
    if name in ("delta_mu", LOAD):
        return n
    if name == "R_E":
        return -n
    if s == 0.0:
        raise UsageError("the sensitivities need a disc speed > 0 (at 0 the sliding "
                         "linearization has no slope to differentiate)")
    sd = s ** p.delta
    if name == SPEED:
        return n * ((p.delta - 1.0) - p.delta * sd)
    if name == "omega_s":
        return n * (p.delta * sd - p.delta)
    if name == "delta":  # d/d ln delta = delta d/d delta
        return n * p.delta * (1.0 / p.delta + math.log(s) * (1.0 - sd))
    raise ValueError(f"{name!r} does not enter the friction slope")


def jacobian_derivative(F: float, Omega: float, p: Parameters, name: str) -> np.ndarray:
    """dA/d ln x (14x14) of physics.jacobian at (F [N], Omega [rad/s]) for x a physics
    parameter name, "F" or "Omega"; analytic (see the module docstring)."""
    M, C, K = physics.mass_damping_stiffness(F, Omega, p)
    dA = np.zeros((14, 14))
    if name in _SPRINGS:
        unit = p.with_values(**{k: 0.0 for k in _SPRINGS}).with_values(**{name: 1.0})
        _, Cu, Ku = physics.mass_damping_stiffness(0.0, Omega, unit)  # F = 0: no friction slope
        dA = _state_matrix(M, Cu, Ku) - _state_matrix(M, np.zeros((7, 7)), np.zeros((7, 7)))
        return getattr(p, name) * dA
    if name in _MASS_ROWS:
        A = _state_matrix(M, C, K)
        for i in _MASS_ROWS[name]:
            dA[i + 7, :] = -A[i + 7, :]  # A row ~ 1/m: d/d ln m = -row
        return dA
    if name in _FRICTION or name in (LOAD, SPEED):
        dn = friction_slope_derivative(F, Omega, p, name)
        dA[7, 7] = dn / p.m1
        dA[8, 8] = dn / p.m2
        return dA
    if name in ("mu_c", "A_piston"):
        return dA
    raise UsageError(f"unknown parameter {name!r}: one of {', '.join(NAMES)}")


# --------------------------------------------------------------------------- d lambda

@dataclass
class EigenSystem:
    """Eigenvalues with left (w) and right (v) eigenvectors as columns, least stable first."""

    eigenvalues: np.ndarray
    left: np.ndarray
    right: np.ndarray


def eigensystem(F: float, rpm: float, p: Parameters) -> EigenSystem:
    import scipy.linalg  # here, not at the top: the figure process imports this module too

    A = np.array(physics.jacobian(float(F), float(rpm) * RPM, p))
    lam, W, V = scipy.linalg.eig(A, left=True, right=True)
    order = np.lexsort((-lam.imag, -lam.real))
    return EigenSystem(lam[order], W[:, order], V[:, order])


def eigenvalue_derivative(es: EigenSystem, k: int, dA: np.ndarray) -> complex:
    """d lambda_k = w^H dA v / (w^H v) for eigenvalue k of an EigenSystem."""
    w, v = es.left[:, k], es.right[:, k]
    return complex(np.conj(w) @ dA @ v / (np.conj(w) @ v))


def _level_index(es: EigenSystem, level: int) -> int:
    """Index of the level-th largest real part (the eigenvalue that crosses at the boundary)."""
    return int(np.argsort(-es.eigenvalues.real, kind="stable")[level - 1])


def real_part_derivatives(F: float, rpm: float, p: Parameters, k: Optional[int] = None,
                          level: Optional[int] = None, names: Sequence[str] = NAMES,
                          with_operating: bool = False) -> Dict[str, float]:
    """{name: d Re lambda / d ln x} [1/s] of eigenvalue k (or of the level-th largest real
    part, or of the least stable one) at (F, rpm); with_operating also for "F" and "Omega"."""
    es = eigensystem(F, rpm, p)
    if k is None:
        k = _level_index(es, level) if level else 0
    Omega = float(rpm) * RPM
    keys = list(names) + ([LOAD, SPEED] if with_operating else [])
    return {n: eigenvalue_derivative(es, k, jacobian_derivative(F, Omega, p, n)).real
            for n in keys}


# --------------------------------------------------------------------------- the point

@dataclass
class Sensitivity:
    """First-order sensitivities at one operating point (F [N], rpm) of the brake p.

    held: "force" or "pressure" (with "pressure" the clamp force follows A_piston: F = P A)
    derivatives: d Re lambda / d ln p [1/s] of the least stable eigenvalue
    elasticities: {"critical_force": ..., "critical_speed": ..., "critical_pressure": ...}
    of d ln X / d ln p (nan where X is 0 or inf)
    """

    F: float
    rpm: float
    held: str
    growth_rate: float
    frequency: float
    critical_force: float
    critical_speed: float
    derivatives: Dict[str, float]
    elasticities: Dict[str, Dict[str, float]]
    parameters: Parameters = field(repr=False, default=None)

    def ranked(self, by: str = "critical_force") -> List[str]:
        """Parameter names by decreasing |effect| on `by` ("growth_rate" or an elasticity)."""
        vals = self.derivatives if by == "growth_rate" else self.elasticities[by]
        return sorted(vals, key=lambda n: -abs(vals[n]) if math.isfinite(vals[n]) else 0.0)


def _nan_dict(names) -> Dict[str, float]:
    return {n: math.nan for n in names}


def critical_speed(F: float, p: Parameters, level: int = 2) -> float:
    """boundary.critical_speed(F, level, p), or nan for delta < 1: there the friction slope
    is unbounded at vanishing speed, so "the speed below which the brake is unstable" has no
    finite lower end for the root search (and for delta > 1 the slope vanishes there, so
    boundary's convention gives 0: an unstable band of speeds has no critical speed in that
    sense either; its elasticities are nan)."""
    if p.delta < 1.0:
        return math.nan
    return boundary.critical_speed(F, level=level, p=p)


def critical_force_elasticities(rpm: float, p: Parameters, level: int = 2,
                                F_crit: Optional[float] = None) -> Dict[str, float]:
    """{name: d ln F_crit / d ln p} at disc speed rpm by the implicit function theorem on the
    crossing eigenvalue's real part at (boundary.critical_force(rpm, level, p), rpm)."""
    Fc = boundary.critical_force(rpm, level=level, p=p) if F_crit is None else F_crit
    if not (0.0 < Fc < math.inf):
        return _nan_dict(NAMES)
    d = real_part_derivatives(Fc, rpm, p, level=level, with_operating=True)
    return {n: -d[n] / d[LOAD] for n in NAMES}


def critical_speed_elasticities(F: float, p: Parameters, level: int = 2,
                                rpm_crit: Optional[float] = None, pressure_held: bool = False
                                ) -> Dict[str, float]:
    """{name: d ln v_crit / d ln p} at clamp force F by the implicit function theorem at
    (F, boundary.critical_speed(F, level, p)). pressure_held: the load is a line pressure, so
    A_piston also moves F (F = P A_piston)."""
    vc = critical_speed(F, p, level) if rpm_crit is None else rpm_crit
    if not (0.0 < vc < math.inf):
        return _nan_dict(NAMES)
    d = real_part_derivatives(F, vc, p, level=level, with_operating=True)
    if pressure_held:
        d["A_piston"] += d[LOAD]
    return {n: -d[n] / d[SPEED] for n in NAMES}


def at_point(F: float, rpm: float, p: Parameters, pressure_held: bool = False,
             level: int = 2) -> Sensitivity:
    """All sensitivities at (F [N], rpm) for the brake p (see the module docstring)."""
    if isinstance(rpm, (int, float)) and rpm == 0 and F > 0:
        from harness.analysis import linear

        n = linear.spectrum(F, 0.0, p).n_unstable
        raise UsageError(f"at 0 rpm and {F:g} N the linings stick to the disc at rest (the one "
                         f"rule for 0 rpm, as in stability and modes): the stuck brake, "
                         f"{'stable' if n == 0 else f'{n} unstable eigenvalues'}, has no sliding "
                         "friction to differentiate; give a disc speed > 0 rpm")
    if not (isinstance(rpm, (int, float)) and rpm > 0 and math.isfinite(rpm)):
        raise UsageError(f"the sensitivities need a disc speed > 0 rpm, got {rpm!r}")
    es = eigensystem(F, rpm, p)
    d = real_part_derivatives(F, rpm, p, k=0, with_operating=True)
    deriv = {n: d[n] for n in NAMES}
    if pressure_held:
        deriv["A_piston"] += d[LOAD]
    fam = boundary.SlopeFamily.of(p)   # the direct path's values without a brentq each
    if fam is None:
        Fc, vc = boundary.critical_force(rpm, level=level, p=p), critical_speed(F, p, level)
    else:
        Fc = fam.critical_force(rpm, level)
        vc = math.nan if p.delta < 1.0 else fam.critical_speed(F, level)
    ef = critical_force_elasticities(rpm, p, level, Fc)
    ev = critical_speed_elasticities(F, p, level, vc, pressure_held)
    ep = {n: ef[n] - (1.0 if n == "A_piston" else 0.0) for n in NAMES}
    top = es.eigenvalues[0]
    return Sensitivity(float(F), float(rpm), "pressure" if pressure_held else "force",
                       float(top.real), abs(float(top.imag)) / (2 * math.pi), Fc, vc, deriv,
                       {"critical_force": ef, "critical_speed": ev, "critical_pressure": ep}, p)


def over_envelope(forces: Sequence[float], speeds: Sequence[float], p: Parameters,
                  pressure_held: bool = False) -> tuple[Sensitivity, List[Sensitivity]]:
    """(the sensitivities at the envelope's worst point, at every point): the worst point is
    the one whose least stable eigenvalue has the largest real part."""
    pts = [at_point(f, v, p, pressure_held) for v in speeds for f in forces]
    return max(pts, key=lambda s: s.growth_rate), pts
