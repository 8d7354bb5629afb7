"""Eigenvalue analysis of the linearized model (paper eqs. 10-12) with numpy.

The Jacobian comes from discbrake7dof.physics (the single source of the model);
this module only does the linear algebra and summarizes the spectrum.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from discbrake7dof import physics
from discbrake7dof.physics import RPM, Parameters
#: real parts above this [1/s] count as unstable: the FMU's own threshold (its live
#: n_unstable output), so that the harness and the FMU count alike
from discbrake7dof.stability import ZERO_TOL  # noqa: F401  (re-exported for the harness)


@dataclass(frozen=True)
class Spectrum:
    """Stability of the sliding equilibrium at one operating point.

    n_unstable: eigenvalues with positive real part (0, 2, 4, 6)
    growth_rate: largest real part [1/s]
    frequency: |Im|/(2 pi) of that eigenvalue [Hz]
    damping_ratio: -Re/|lambda| of that eigenvalue [-] (negative when unstable)
    """

    F: float
    rpm: float
    n_unstable: int
    growth_rate: float
    frequency: float
    damping_ratio: float


#: the disc speed, as a fraction of omega_s, at which the sliding linearization's limit
#: Omega -> 0+ is taken when delta < 1 (mu's slope is infinite at zero slip there)
ZERO_SPEED_LIMIT = 1e-9


def eigenvalues(F: float, Omega: float, p: Parameters) -> np.ndarray:
    """The 14 eigenvalues of the sliding linearization (the Jacobian) at clamp force F [N]
    and disc speed Omega [rad/s]. At Omega = 0 this is the limit Omega -> 0+ (for delta < 1,
    whose friction slope is infinite at zero slip, taken at ZERO_SPEED_LIMIT * omega_s): the
    boundary curves' end at zero speed. The stability of the brake at Omega = 0 itself is
    that of the stuck brake (spectrum, stuck_eigenvalues)."""
    if Omega == 0.0 and p.delta < 1.0:
        Omega = ZERO_SPEED_LIMIT * p.omega_s
    return np.linalg.eigvals(np.array(physics.jacobian(F, Omega, p)))


#: the coordinates (physics.COORDINATES indices) free to move when both linings stick: the
#: caliper's y and the x-block; the linings' tangential DOFs y1, y2 are held
STUCK_COORDINATES = (2, 3, 4, 5, 6)


def stuck_matrix(F: float, p: Parameters) -> np.ndarray:
    """The 10x10 state matrix of the brake with both linings stuck to a disc at rest
    (Omega = 0, F > 0), states [q_k, dq_k] for k in STUCK_COORDINATES; friction does not
    enter."""
    M, C, K = physics.mass_damping_stiffness(F, p.omega_s, p)
    keep = list(STUCK_COORDINATES)
    Mi = np.diag([1.0 / M[i] for i in keep])
    Ck = np.array(C)[np.ix_(keep, keep)]
    Kk = np.array(K)[np.ix_(keep, keep)]
    n = len(keep)
    return np.block([[np.zeros((n, n)), np.eye(n)], [-Mi @ Kk, -Mi @ Ck]])


def stuck_eigenvalues(F: float, p: Parameters) -> np.ndarray:
    """The 10 eigenvalues of the brake with both linings stuck to a disc at rest (Omega = 0,
    F > 0): the caliper's y and the x-block, the linings' tangential DOFs held. As the FMU's
    live outputs (discbrake7dof.stability) count them; friction does not enter."""
    return np.linalg.eigvals(stuck_matrix(F, p))


def state_matrix(F: float, rpm: float, p: Parameters) -> tuple[np.ndarray, tuple, bool]:
    """The one rule for the linearization at an operating point, for every verb that
    linearizes at a point (stability, modes, sensitivity, drag's eigenvalues): (A, the
    14-state indices its states are, stuck). Sliding: the Jacobian (14 states; at 0 rpm with
    F = 0, the limit of eigenvalues()). At rpm = 0 with F > 0 there is no sliding equilibrium,
    the linings stick (discbrake7dof.stability.is_stuck, as the FMU's live outputs): the stuck
    brake's 10 states, stuck = True."""
    from discbrake7dof.stability import is_stuck

    Omega = float(rpm) * RPM
    if is_stuck(float(F), Omega):
        n = len(physics.COORDINATES)
        idx = tuple(STUCK_COORDINATES) + tuple(n + k for k in STUCK_COORDINATES)
        return stuck_matrix(F, p), idx, True
    if Omega == 0.0 and p.delta < 1.0:
        Omega = ZERO_SPEED_LIMIT * p.omega_s
    return np.array(physics.jacobian(float(F), Omega, p)), tuple(range(14)), False


def spectrum(F: float, rpm: float, p: Parameters) -> Spectrum:
    """Summarize the eigenvalues at clamp force F [N] and disc speed rpm: those of the sliding
    equilibrium, or at rpm = 0 with F > 0 (no sliding equilibrium: the linings stick) those
    of the stuck brake, as the FMU's live outputs."""
    lam = np.linalg.eigvals(state_matrix(F, rpm, p)[0])
    k = int(np.argmax(lam.real))
    top = lam[k]
    mag = abs(top)
    return Spectrum(F=float(F), rpm=float(rpm), n_unstable=int(np.sum(lam.real > ZERO_TOL)),
                    growth_rate=float(top.real), frequency=float(abs(top.imag) / (2 * np.pi)),
                    damping_ratio=float(-top.real / mag) if mag > 0 else 0.0)


def growth_rate(F: float, rpm: float, p: Parameters) -> float:
    """Largest real part of the eigenvalues [1/s] at (F [N], rpm), by state_matrix's rule
    (the stuck brake at 0 rpm with F > 0)."""
    return float(np.linalg.eigvals(state_matrix(F, rpm, p)[0]).real.max())
