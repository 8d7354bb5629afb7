"""Live stability of the linearization at the current inputs, in plain Python.

The FMU reports, at every communication point, for its current inputs (clamp
force F, disc speed Omega) and parameters:

    n_unstable          eigenvalues of the 14x14 Jacobian with real part > ZERO_TOL
    growth_rate         the largest real part [1/s]
    unstable_frequency  |Im| / (2 pi) of that least-stable eigenvalue [Hz], whether or
                        not it is unstable

The eigenvalues are those of physics.jacobian(F, Omega, p), found without numpy
(this module runs inside the FMU, in any FMI host): the Jacobian is the
first-order form of M q'' + C q' + K q = 0 with M, C, K from
physics.mass_damping_stiffness, so its eigenvalues are the 14 roots s of
det(M s^2 + C s + K) = 0. The structure of the model is used, not assumed:

* x and y are coupled only through F, so C and K are block diagonal: the y-block
  (q = y1, y2, yc, indices 0..2, the only one the friction slope enters, and so
  the only one that can go unstable) and the x-block (indices 3..6, independent
  of F and Omega, solved once per parameter set and cached). If a block
  structure is ever violated the full 7-DOF problem is solved instead.
* When swapping the two linings (indices 0 <-> 1, and 3 <-> 4) leaves a block
  unchanged (m1 == m2 and the default parameters) it splits exactly into an
  anti-phase part (the lining difference y1 - y2: one DOF, a closed-form
  quadratic) and an in-phase part (y1 + y2 with yc: two DOFs, a quartic).
* Anything else (m1 != m2, ...) is solved as it is.

Polynomials of degree > 2 are solved by the Aberth-Ehrlich simultaneous
iteration, with the Newton ratio p/p' evaluated directly from the matrix
polynomial as 1 / trace(A(s)^-1 A'(s)), A(s) = M s^2 + C s + K (complex
Gaussian elimination), so no characteristic-polynomial coefficients are formed
and every root is polished against the matrices themselves.

Cost: the x-block is cached; for the y-block Aberth starts from the previous call's
roots, so a call after a small input change takes about 4 iterations (about 0.15 ms
for the symmetric split, 0.5 ms for a general 3-DOF y-block in CPython). The slave
calls live_outputs only when (F, Omega) changed since the previous communication
point.

Zero disc speed (Omega == 0 with F > 0): there is no sliding equilibrium; the
linings stick to the disc. The outputs then describe the stuck system: the
linings' tangential DOFs are held (y1, y2 fixed to the disc), leaving the caliper
y mode on its support and the lining springs/dampers (M[2], C[2][2], K[2][2] of
the y-block) plus the unchanged x-block. With non-negative damping all of those
are damped, so n_unstable = 0 and growth_rate < 0, unstable_frequency is the
frequency of the least-damped of those modes. With F == 0 there is no friction at
all (nothing to stick or to slide), so the sliding linearization, whose friction
slope is then zero, applies at every speed including 0.
"""
from __future__ import annotations

import cmath
import math
from functools import lru_cache

from . import physics

#: real parts above this [1/s] count as unstable (the same threshold as harness.linear)
ZERO_TOL = 1e-9

_TWO_PI = 2.0 * math.pi
_Y = (0, 1, 2)
_X = (3, 4, 5, 6)


# --------------------------------------------------------------------------- public API

def is_stuck(F: float, Omega: float) -> bool:
    """True when the linings stick (no sliding equilibrium): Omega == 0 and F > 0."""
    return Omega == 0.0 and F > 0.0


def eigenvalues(F: float, Omega: float, p: physics.Parameters,
                warm: dict | None = None):
    """The eigenvalues (complex) of the linearization at (F [N], Omega [rad/s]).

    14 values (the Jacobian's) while sliding; 10 when stuck (see the module
    docstring: caliper y with the linings held, plus the x-block).
    warm: the caller's store of starting roots (see WarmStart); None starts cold,
    so the result depends on the arguments alone.
    """
    warm = {} if warm is None else warm
    # F == 0: no friction, so the matrices do not depend on Omega; take them at a speed
    # where the friction slope is finite (for delta < 1 it is unbounded at Omega = 0)
    M, C, K = physics.mass_damping_stiffness(F, Omega if F != 0.0 else p.omega_s, p)
    if not _decoupled(C, K):
        return _qep_split(M, C, K, tuple(range(7)), (0, 1), warm)
    if is_stuck(F, Omega):
        y = _qep_roots(*_block(M, C, K, (2,)), warm)
    else:
        y = _qep_split(M, C, K, _Y, (0, 1), warm)
    return list(y) + list(_x_block_eigenvalues(_block_key(M, C, K, _X)))


def summary(eigs):
    """(n_unstable, growth_rate [1/s], unstable_frequency [Hz]) of a list of eigenvalues:
    the frequency of the least-stable mode when it is unstable, 0.0 when none is (a
    frequency that does not squeal is not reported as one)."""
    n = sum(1 for s in eigs if s.real > ZERO_TOL)
    top = max(eigs, key=lambda s: s.real)
    return n, top.real, abs(top.imag) / _TWO_PI if n > 0 else 0.0


def live_outputs(F: float, Omega: float, p: physics.Parameters,
                 warm: dict | None = None):
    """(n_unstable, growth_rate [1/s], unstable_frequency [Hz]) at (F [N], Omega [rad/s]).

    warm: an FMU instance's own store of starting roots (the slave keeps one per
    instance and saves it with the FMU state, so replays are bit-identical and
    instances never share history); None: a cold start.
    """
    return summary(eigenvalues(F, Omega, p, warm))


# --------------------------------------------------------------------------- structure

def _decoupled(C, K) -> bool:
    return all(C[i][j] == 0.0 and K[i][j] == 0.0 and C[j][i] == 0.0 and K[j][i] == 0.0
               for i in _Y for j in _X)


def _block(M, C, K, idx):
    return ([M[i] for i in idx], [[C[i][j] for j in idx] for i in idx],
            [[K[i][j] for j in idx] for i in idx])


def _block_key(M, C, K, idx):
    m, c, k = _block(M, C, K, idx)
    return tuple(m), tuple(map(tuple, c)), tuple(map(tuple, k))


@lru_cache(maxsize=64)
def _x_block_eigenvalues(key):
    """x-block roots; the block does not depend on F or Omega, so this is cached."""
    m, c, k = key
    return tuple(_qep_split(list(m), [list(r) for r in c], [list(r) for r in k],
                            tuple(range(len(m))), (0, 1), {}))  # cold start: cached globally


def _qep_split(M, C, K, idx, pair, warm):
    """Roots of det(M s^2 + C s + K) over the DOFs idx, split by the lining symmetry.

    pair: positions (within idx) of the inner and outer lining. If swapping them
    leaves M, C and K unchanged, the problem splits into the anti-phase DOF
    (e = (1, -1, 0, ...)/2 difference) and the in-phase system on the remaining DOFs.
    """
    m, c, k = _block(M, C, K, idx)
    a, b = pair
    n = len(m)
    perm = list(range(n))
    perm[a], perm[b] = b, a
    symmetric = m[a] == m[b] and all(
        mat[i][j] == mat[perm[i]][perm[j]] for mat in (c, k) for i in range(n) for j in range(n))
    if not symmetric:
        return _qep_roots(m, c, k, warm)
    # anti-phase: q_a = -q_b = u, the others 0 (they decouple by symmetry)
    anti = _qep_roots([m[a]], [[c[a][a] - c[a][b]]], [[k[a][a] - k[a][b]]], warm)
    # in-phase: q_a = q_b = v; rows a and the others, columns v (= a + b) and the others
    rest = [i for i in range(n) if i != b]

    def reduce(mat):
        out = []
        for i in rest:
            row = []
            for j in rest:
                row.append(mat[i][a] + mat[i][b] if j == a else mat[i][j])
            out.append(row)
        return out

    inphase = _qep_roots([m[i] for i in rest], reduce(c), reduce(k), warm)
    return list(anti) + list(inphase)


# --------------------------------------------------------------------------- root finding

def _qep_roots(m, c, k, warm):
    """The 2n roots s of det(diag(m) s^2 + c s + k) = 0 (m: n masses > 0)."""
    n = len(m)
    if n == 1:
        return _quadratic(m[0], c[0][0], k[0][0])
    return _aberth(m, c, k, warm)


def _quadratic(a, b, c):
    """Both roots of a s^2 + b s + c = 0 (a > 0), without cancellation."""
    disc = b * b - 4.0 * a * c
    if disc < 0.0:
        re, im = -b / (2.0 * a), math.sqrt(-disc) / (2.0 * a)
        return [complex(re, im), complex(re, -im)]
    q = -0.5 * (b + math.copysign(math.sqrt(disc), b))
    if q == 0.0:
        return [0j, 0j]
    return [complex(q / a), complex(c / q)]


def _det3(a):
    return (a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])
            - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
            + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]))


def _newton_ratio(m, c, k, s):
    """p(s) / p'(s) for p(s) = det(A(s)), A = diag(m) s^2 + c s + k: 1 / tr(A^-1 A').

    n = 2, 3: p and p' explicitly (Jacobi: p' = sum of determinants with one column of
    A replaced by that of A' = diag(2 m s) + c); larger n: complex Gaussian elimination.
    """
    n = len(m)
    if n <= 3:
        A = [[c[i][j] * s + k[i][j] for j in range(n)] for i in range(n)]
        D = [[c[i][j] + 0j for j in range(n)] for i in range(n)]
        for i in range(n):
            A[i][i] += m[i] * s * s
            D[i][i] += 2.0 * m[i] * s
        if n == 2:
            det = A[0][0] * A[1][1] - A[0][1] * A[1][0]
            ddet = (D[0][0] * A[1][1] + A[0][0] * D[1][1] - D[0][1] * A[1][0] - A[0][1] * D[1][0])
        else:
            det = _det3(A)
            ddet = 0j
            for j in range(3):
                ddet += _det3([[D[i][t] if t == j else A[i][t] for t in range(3)] for i in range(3)])
        if det == 0:
            return 0j
        if ddet == 0:
            return complex(math.inf)
        return det / ddet
    A = [[c[i][j] * s + k[i][j] for j in range(n)] for i in range(n)]
    D = [[c[i][j] + 0j for j in range(n)] for i in range(n)]
    for i in range(n):
        A[i][i] += m[i] * s * s
        D[i][i] += 2.0 * m[i] * s
    # Gaussian elimination with partial pivoting on [A | D]; tr(A^-1 D) from the solution
    aug = [A[i] + D[i] for i in range(n)]
    for col in range(n):
        piv = max(range(col, n), key=lambda r: abs(aug[r][col]))
        if aug[piv][col] == 0:
            return 0j  # s is a root (to working precision)
        aug[col], aug[piv] = aug[piv], aug[col]
        pc = aug[col]
        inv = 1.0 / pc[col]
        for r in range(col + 1, n):
            f = aug[r][col] * inv
            if f != 0:
                row = aug[r]
                for j in range(col, 2 * n):
                    row[j] -= f * pc[j]
    trace = 0j
    # back substitution for each right-hand column j, keeping only X[j][j]
    for j in range(n):
        x = [0j] * n
        for i in range(n - 1, -1, -1):
            acc = aug[i][n + j]
            for t in range(i + 1, n):
                acc -= aug[i][t] * x[t]
            x[i] = acc / aug[i][i]
        trace += x[j]
    if trace == 0:
        return complex(math.inf)
    return 1.0 / trace


def _det_scale(m, c, k):
    """A radius for the starting circle: |det k / prod m| ** (1 / 2n), the roots' geometric mean."""
    n = len(m)
    kk = [list(map(float, row)) for row in k]
    det = 1.0
    for col in range(n):  # real determinant by elimination
        piv = max(range(col, n), key=lambda r: abs(kk[r][col]))
        if kk[piv][col] == 0.0:
            det = 0.0
            break
        if piv != col:
            kk[col], kk[piv] = kk[piv], kk[col]
            det = -det
        det *= kk[col][col]
        for r in range(col + 1, n):
            f = kk[r][col] / kk[col][col]
            for j in range(col, n):
                kk[r][j] -= f * kk[col][j]
    prod_m = 1.0
    for v in m:
        prod_m *= v
    if det != 0.0:
        return abs(det / prod_m) ** (1.0 / (2 * n))
    guess = max(abs(k[i][i]) / m[i] for i in range(n)) ** 0.5
    if guess == 0.0:
        guess = max(abs(c[i][i]) / m[i] for i in range(n))
    return guess if guess > 0.0 else 1.0


def _aberth(m, c, k, warm: dict, max_iter: int = 500):
    """Aberth-Ehrlich iteration for the 2n roots of det(A(s)), then a Newton polish.

    warm: the caller's store {problem size: last roots}. It starts from the previous
    call's roots for the same size when there are any (inputs usually change a
    little between communication points, so few iterations are needed; the result
    depends on the start only in the last bits), else from a circle.
    """
    n = len(m)
    N = 2 * n
    r = _det_scale(m, c, k)
    z = list(warm.get(N, ()))
    if len(z) != N or len(set(z)) != N or not all(cmath.isfinite(v) for v in z):
        z = [r * cmath.exp(1j * (_TWO_PI * i / N + 0.4)) for i in range(N)]
    for _ in range(max_iter):
        biggest = 0.0
        for i in range(N):
            zi = z[i]
            w = _newton_ratio(m, c, k, zi)
            if w == 0:
                continue
            sigma = 0j
            for j in range(N):
                if j != i:
                    d = zi - z[j]
                    if d != 0:
                        sigma += 1.0 / d
            denom = 1.0 - w * sigma
            step = w / denom if denom != 0 else w
            z[i] = zi - step
            rel = abs(step) / (abs(z[i]) + r * 1e-3)
            if rel > biggest:
                biggest = rel
        if biggest < 1e-14:
            break
    for i in range(N):  # a plain Newton step against the matrices
        w = _newton_ratio(m, c, k, z[i])
        if cmath.isfinite(w) and abs(w) <= 1e-6 * (abs(z[i]) + r):  # else keep Aberth's value
            z[i] -= w
    if all(cmath.isfinite(v) for v in z):
        warm[N] = tuple(z)
    return z
