"""Physics of the 7-DOF fixed-caliper disc-brake model of Hu & Liu (2017).

This module is the single source of truth for the model: parameters and their
defaults, the Stribeck friction law (paper eqs. 4-7), the equations of motion
(paper eq. 1), the equilibrium (eq. 9) and the linearization about it
(eqs. 10-12). The FMU slave, the FMU's integrator and the harness all import it.

Run-time code uses only the Python standard library so that the FMU runs in C
hosts (fmuCheck, OMSimulator, ...) and lets them exit cleanly.

Coordinates (paper Table/Figure 2)::

    q = (y1, y2, yc, x1, x2, xc, xd)        [m]
    z = (q, dq/dt)                           14 states

x is the clamping direction (normal to the disc), y the tangential direction in
which the disc surface slides. Units are SI throughout; the disc speed is an
angular speed Omega in rad/s and the Stribeck speed omega_s is in rad/s too
(the paper gives v_s = 257.75876 rpm).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields, asdict, replace

RPM = 2.0 * math.pi / 60.0
"""One revolution per minute in rad/s."""

#: names of the generalized coordinates, in state order
COORDINATES = ("y1", "y2", "yc", "x1", "x2", "xc", "xd")


@dataclass(frozen=True)
class Parameters:
    """Model parameters (paper Tables 1 and 2), SI units.

    Attributes:
        m1: inner lining mass m1 [kg]
        m2: outer lining mass m2 [kg]
        mc: caliper mass mc [kg]
        md: disc mass md [kg]
        k1: lining-disc contact stiffness along x, k1dx = k2dx [N/m]
        k2: lining-caliper stiffness along y, k1cy = k2cy [N/m]
        k3: lining-caliper stiffness along x, k1cx = k2cx [N/m]
        k4: disc support stiffness along x [N/m]
        k5: caliper support stiffness along x [N/m]
        k6: caliper support stiffness along y [N/m]
        c1..c6: dampers paired with k1..k6 [N.s/m]
        mu_c: Coulomb level of the Stribeck curve mu_c [-]
        delta_mu: static minus Coulomb friction coefficient, Delta mu [-]
        omega_s: Stribeck speed v_s as a disc angular speed [rad/s]
        delta: Stribeck exponent delta [-] (paper: 1)
        R_E: effective friction radius R_E [m] (0.118 m, see docs/model.md)
        A_piston: effective piston area, clamp force F = p * A_piston [m2]
    """

    m1: float = 0.35
    m2: float = 0.35
    mc: float = 5.56
    md: float = 7.04
    k1: float = 1.5e5
    k2: float = 7.5e5
    k3: float = 7.5e5
    k4: float = 1.0e6
    k5: float = 1.5e6
    k6: float = 1.5e6
    c1: float = 5.0
    c2: float = 30.0
    c3: float = 15.0
    c4: float = 40.0
    c5: float = 50.0
    c6: float = 50.0
    mu_c: float = 0.27090
    delta_mu: float = 0.14479
    omega_s: float = 257.75876 * RPM
    delta: float = 1.0
    R_E: float = 0.118
    A_piston: float = 3.6e-4

    def validated(self) -> "Parameters":
        """Return self after checking every value; raise ValueError naming the bad one."""
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value):
                raise ValueError(f"parameter {f.name} must be a finite number, got {value!r}")
        for name in ("m1", "m2", "mc", "md", "R_E", "A_piston", "omega_s", "delta"):
            if getattr(self, name) <= 0.0:
                raise ValueError(f"parameter {name} must be > 0, got {getattr(self, name)!r}")
        for name in ("k1", "k2", "k3", "k4", "k5", "k6", "c1", "c2", "c3", "c4", "c5", "c6",
                     "mu_c", "delta_mu"):
            if getattr(self, name) < 0.0:
                raise ValueError(f"parameter {name} must be >= 0, got {getattr(self, name)!r}")
        return self

    def with_values(self, **changes: float) -> "Parameters":
        """A copy with some values changed (unknown names raise TypeError)."""
        return replace(self, **changes)

    def as_dict(self) -> dict:
        return asdict(self)


DEFAULT = Parameters()

#: Standard errors of the paper's Stribeck fit (Table 1), same units as Parameters.
FIT_STANDARD_ERROR = {"mu_c": 0.00278, "delta_mu": 0.00230, "omega_s": 10.03653 * RPM}


# --------------------------------------------------------------------------- friction

def stribeck_mu(slip_speed: float, p: Parameters) -> float:
    """Friction coefficient mu(|v_rel|) of eq. 7 for a slip speed >= 0 [rad/s].

    mu = mu_c + Delta mu * exp(-(|v_rel| / omega_s) ** delta)
    """
    s = abs(slip_speed) / p.omega_s
    if p.delta == 1.0:
        return p.mu_c + p.delta_mu * math.exp(-s)
    return p.mu_c + p.delta_mu * math.exp(-(s ** p.delta))


def static_mu(p: Parameters) -> float:
    """Static friction coefficient mu_s = mu_c + Delta mu (the stick limit)."""
    return p.mu_c + p.delta_mu


def relative_speed(Omega: float, v_y: float, p: Parameters) -> float:
    """Slip speed of a lining v_rel = Omega - v_y / R_E [rad/s] (eq. 4, in rad/s).

    Omega: disc angular speed [rad/s]; v_y: tangential lining velocity [m/s].
    """
    return Omega - v_y / p.R_E


def friction_force(F: float, Omega: float, v_y: float, p: Parameters) -> float:
    """Friction force on one lining along +y [N] (eq. 7) while it slides.

    Ff = sgn(v_rel) F mu(|v_rel|); at v_rel = 0 exactly this returns 0: whether a
    lining sticks is decided by the integrator (see stick_force / static_mu).
    """
    v_rel = relative_speed(Omega, v_y, p)
    if v_rel == 0.0:
        return 0.0
    return math.copysign(F * stribeck_mu(v_rel, p), v_rel)


def clamp_force(pressure: float, p: Parameters) -> float:
    """Clamp force on each lining F = p * A_piston [N]; negative pressure counts as 0."""
    return max(pressure, 0.0) * p.A_piston


def brake_torque(Ff1: float, Ff2: float, p: Parameters) -> float:
    """Brake torque of the two linings on the disc T = (Ff1 + Ff2) * R_E [N.m].

    Ff1, Ff2: friction forces of the disc on the inner and outer lining along +y [N]
    (eq. 7; the sticking forces while stuck), R_E the effective friction radius [m].
    By reaction the linings push the disc surface along -y with Ff1 + Ff2, so T is the
    torque opposing positive disc rotation: > 0 while braking at Omega > 0, < 0 in
    reverse rotation.
    """
    return (Ff1 + Ff2) * p.R_E


# --------------------------------------------------------------------------- motion

def y_accelerations(y1, y2, yc, u1, u2, uc, Ff1, Ff2, p: Parameters):
    """Tangential accelerations (y1'', y2'', yc'') of eq. 1 [m/s2].

    y*: displacements [m], u*: velocities [m/s], Ff1, Ff2: friction forces [N].
    """
    a1 = (Ff1 - p.c2 * (u1 - uc) - p.k2 * (y1 - yc)) / p.m1
    a2 = (Ff2 - p.c2 * (u2 - uc) - p.k2 * (y2 - yc)) / p.m2
    ac = (-p.c6 * uc + p.c2 * (u1 + u2 - 2.0 * uc) - p.k6 * yc
          + p.k2 * (y1 + y2 - 2.0 * yc)) / p.mc
    return a1, a2, ac


def x_accelerations(x1, x2, xc, xd, w1, w2, wc, wd, F, p: Parameters):
    """Normal accelerations (x1'', x2'', xc'', xd'') of eq. 1 [m/s2].

    x*: displacements [m], w*: velocities [m/s], F: clamp force [N].
    """
    a1 = (-F + p.c1 * (wd - w1) + p.c3 * (wc - w1) + p.k1 * (xd - x1) + p.k3 * (xc - x1)) / p.m1
    a2 = (F - p.c1 * (w2 - wd) - p.c3 * (w2 - wc) - p.k1 * (x2 - xd) - p.k3 * (x2 - xc)) / p.m2
    ac = (-p.c5 * wc + p.c3 * (w1 + w2 - 2.0 * wc) - p.k5 * xc + p.k3 * (x1 + x2 - 2.0 * xc)) / p.mc
    ad = (-p.c4 * wd + p.c1 * (w1 + w2 - 2.0 * wd) - p.k4 * xd + p.k1 * (x1 + x2 - 2.0 * xd)) / p.md
    return a1, a2, ac, ad


def stick_force(y_i, yc, u_i, uc, a_i, m_i, p: Parameters) -> float:
    """Friction force a lining needs to move with the disc (stuck) [N].

    From the lining's y row of eq. 1: Ff = m_i a_i + c2 (u_i - uc) + k2 (y_i - yc),
    with a_i the disc-surface acceleration R_E dOmega/dt (0 for a constant speed).
    The lining stays stuck while |Ff| <= F mu_s.
    """
    return m_i * a_i + p.c2 * (u_i - uc) + p.k2 * (y_i - yc)


def rhs(z, F: float, Omega: float, p: Parameters):
    """Time derivative of the 14-state vector z for sliding linings (eqs. 1, 7).

    Reference form for analysis and tests; the FMU's integrator (stepper.py) uses
    y_accelerations/x_accelerations directly and adds the stick phases.
    """
    y1, y2, yc, x1, x2, xc, xd, u1, u2, uc, w1, w2, wc, wd = z
    Ff1 = friction_force(F, Omega, u1, p)
    Ff2 = friction_force(F, Omega, u2, p)
    ay = y_accelerations(y1, y2, yc, u1, u2, uc, Ff1, Ff2, p)
    ax = x_accelerations(x1, x2, xc, xd, w1, w2, wc, wd, F, p)
    return [u1, u2, uc, w1, w2, wc, wd, *ay, *ax]


# --------------------------------------------------------------------------- equilibrium

def equilibrium(F: float, Omega: float, p: Parameters):
    """Sliding equilibrium of eq. 9: the 14-state vector (velocities zero).

    Ff0 = sgn(Omega) F mu(|Omega|), y1e = y2e = Ff0 (2/k6 + 1/k2) for the symmetric
    case (the general form below also covers m1 != m2 and is exact for any
    parameters), yce = 2 Ff0 / k6, x1e = -F/(k1+k3), x2e = F/(k1+k3), xce = xde = 0.
    At Omega = 0 there is no sliding: the static equilibrium with no friction load
    is returned (linings stuck with unloaded springs).
    """
    Ff0 = math.copysign(F * stribeck_mu(Omega, p), Omega) if Omega != 0.0 else 0.0
    yc = 2.0 * Ff0 / p.k6 if p.k6 > 0 else 0.0
    y1 = yc + Ff0 / p.k2 if p.k2 > 0 else 0.0
    y2 = y1
    xs = x_static(F, p)
    return [y1, y2, yc, *xs, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]


def x_static(F: float, p: Parameters):
    """Static normal displacements (x1, x2, xc, xd) under clamp force F [m].

    Solves the 4x4 stiffness system of the x rows of eq. 1; with the symmetric
    parameters this is x1 = -F/(k1+k3), x2 = F/(k1+k3), xc = xd = 0.
    """
    K = [[p.k1 + p.k3, 0.0, -p.k3, -p.k1],
         [0.0, p.k1 + p.k3, -p.k3, -p.k1],
         [-p.k3, -p.k3, p.k5 + 2 * p.k3, 0.0],
         [-p.k1, -p.k1, 0.0, p.k4 + 2 * p.k1]]
    return solve(K, [-F, F, 0.0, 0.0])


def negative_damping(F: float, Omega: float, p: Parameters) -> float:
    """dFf_i / dy_i' at the sliding equilibrium [N.s/m] (eqs. 10-12).

    For delta = 1: F Delta mu exp(-|Omega|/omega_s) / (omega_s R_E). Positive, so it
    acts as a negative damping on each lining's tangential motion.
    """
    s = abs(Omega) / p.omega_s
    if p.delta == 1.0:
        dmu = p.delta_mu * math.exp(-s) / p.omega_s
    else:
        if s == 0.0:  # slope of s**delta at 0: 0 for delta > 1, unbounded for delta < 1
            dmu = 0.0 if p.delta > 1.0 else math.inf
        else:
            dmu = p.delta_mu * p.delta * s ** (p.delta - 1.0) * math.exp(-(s ** p.delta)) / p.omega_s
    return F * dmu / p.R_E


def mass_damping_stiffness(F: float, Omega: float, p: Parameters):
    """M (diagonal, list), C and K (7x7 nested lists) of the linearized eq. 1.

    M q'' + C q' + K q = f0, with the friction slope folded into C:
    C[i][i] -= dFf/dy_i' for the two linings.
    """
    n = negative_damping(F, Omega, p)
    M = [p.m1, p.m2, p.mc, p.m1, p.m2, p.mc, p.md]
    C = [[0.0] * 7 for _ in range(7)]
    K = [[0.0] * 7 for _ in range(7)]

    def spring(mat, i, j, value):  # a spring/damper between coordinate i and j (j=None: ground)
        mat[i][i] += value
        if j is not None:
            mat[j][j] += value
            mat[i][j] -= value
            mat[j][i] -= value

    # y: linings to caliper (k2, c2), caliper to ground (k6, c6)
    for mat, k2, k6 in ((K, p.k2, p.k6), (C, p.c2, p.c6)):
        spring(mat, 0, 2, k2)
        spring(mat, 1, 2, k2)
        spring(mat, 2, None, k6)
    # x: linings to disc (k1, c1), linings to caliper (k3, c3), supports (k5, c5), (k4, c4)
    for mat, k1, k3, k4, k5 in ((K, p.k1, p.k3, p.k4, p.k5), (C, p.c1, p.c3, p.c4, p.c5)):
        spring(mat, 3, 6, k1)
        spring(mat, 4, 6, k1)
        spring(mat, 3, 5, k3)
        spring(mat, 4, 5, k3)
        spring(mat, 5, None, k5)
        spring(mat, 6, None, k4)
    C[0][0] -= n
    C[1][1] -= n
    return M, C, K


def jacobian(F: float, Omega: float, p: Parameters):
    """14x14 Jacobian A of the state equations at the sliding equilibrium (nested lists).

    z' = A (z - z_e) near the equilibrium; its eigenvalues decide stability (Table 3).
    """
    M, C, K = mass_damping_stiffness(F, Omega, p)
    A = [[0.0] * 14 for _ in range(14)]
    for i in range(7):
        A[i][i + 7] = 1.0
        for j in range(7):
            A[i + 7][j] = -K[i][j] / M[i]
            A[i + 7][j + 7] = -C[i][j] / M[i]
    return A


# --------------------------------------------------------------------------- small linear algebra

def solve(A, b):
    """Solve A x = b by Gaussian elimination with partial pivoting (small dense systems)."""
    n = len(b)
    M = [list(map(float, row)) + [float(bi)] for row, bi in zip(A, b)]
    for k in range(n):
        piv = max(range(k, n), key=lambda r: abs(M[r][k]))
        if M[piv][k] == 0.0:
            raise ZeroDivisionError("singular matrix")
        M[k], M[piv] = M[piv], M[k]
        for r in range(k + 1, n):
            f = M[r][k] / M[k][k]
            if f:
                Mr, Mk = M[r], M[k]
                for c in range(k, n + 1):
                    Mr[c] -= f * Mk[c]
    x = [0.0] * n
    for k in range(n - 1, -1, -1):
        x[k] = (M[k][n] - sum(M[k][c] * x[c] for c in range(k + 1, n))) / M[k][k]
    return x
