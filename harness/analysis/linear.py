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


def eigenvalues(F: float, Omega: float, p: Parameters) -> np.ndarray:
    """The 14 eigenvalues of the Jacobian at clamp force F [N] and disc speed Omega [rad/s]."""
    return np.linalg.eigvals(np.array(physics.jacobian(F, Omega, p)))


def spectrum(F: float, rpm: float, p: Parameters) -> Spectrum:
    """Summarize the eigenvalues at clamp force F [N] and disc speed rpm."""
    lam = eigenvalues(F, rpm * RPM, p)
    k = int(np.argmax(lam.real))
    top = lam[k]
    mag = abs(top)
    return Spectrum(F=float(F), rpm=float(rpm), n_unstable=int(np.sum(lam.real > ZERO_TOL)),
                    growth_rate=float(top.real), frequency=float(abs(top.imag) / (2 * np.pi)),
                    damping_ratio=float(-top.real / mag) if mag > 0 else 0.0)


def growth_rate(F: float, rpm: float, p: Parameters) -> float:
    """Largest real part of the eigenvalues [1/s]."""
    return float(eigenvalues(F, rpm * RPM, p).real.max())
