"""Complex eigenvalue analysis (CEA) of the linearized brake: all 14 modes with their shapes.

At an operating point (clamp force F [N], disc speed [rpm]) the sliding equilibrium's
Jacobian A (discbrake7dof.physics.jacobian, paper eqs. 10-12) has 14 eigenvalues
lambda = sigma + i omega, in complex-conjugate pairs. For each:

* real part sigma [1/s] (> ZERO_TOL: unstable, the FMU's own threshold), imaginary part
  omega [1/s], frequency |omega| / (2 pi) [Hz], damping ratio -sigma / |lambda| [-];
* the right eigenvector v (A v = lambda v) as a mode shape over the 7 coordinates
  (physics.COORDINATES, the displacement half of v): every DOF's magnitude relative to the
  largest one and its phase [deg] relative to that largest DOF (which has magnitude 1 and
  phase 0). A mode shape is defined up to a complex factor; this normalization removes it.

At 0 rpm with F > 0 there is no sliding equilibrium: the linings stick, and the modes are
those of the stuck brake (10: y1 and y2 held), by the one rule every verb follows
(harness.analysis.linear.state_matrix; ``discbrake stability`` and the FMU's live outputs
alike, docs/model.md).

Modes are listed least stable first (real part descending; of a conjugate pair the one with
positive imaginary part first), so ``ModePoint.modes[0]`` is the mode whose real part is the
FMU's ``growth_rate`` output and ``harness.analysis.linear.spectrum``'s growth rate.

Units: F [N], rpm, real/imag [1/s], frequency [Hz], phase [deg].
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import List, Sequence

import numpy as np

from discbrake7dof import physics
from discbrake7dof.physics import RPM, Parameters

from harness.analysis import linear
from harness.analysis.linear import ZERO_TOL
from harness.errors import UsageError

#: the 7 degrees of freedom a mode shape is given over (state order)
DOFS = physics.COORDINATES
#: relative magnitudes below this are round-off (a DOF the mode does not move): 0, phase 0
SHAPE_ZERO = 1e-12


@dataclass(frozen=True)
class Mode:
    """One eigenvalue of the Jacobian and its right eigenvector.

    eigenvalue: lambda [1/s]; vector: the 14-state right eigenvector (unit 2-norm);
    magnitude, phase_deg: the mode shape over DOFS (relative to the largest DOF).
    """

    eigenvalue: complex
    vector: np.ndarray
    magnitude: np.ndarray
    phase_deg: np.ndarray

    @property
    def real(self) -> float:
        return float(self.eigenvalue.real)

    @property
    def imag(self) -> float:
        return float(self.eigenvalue.imag)

    @property
    def frequency(self) -> float:
        """|Im lambda| / (2 pi) [Hz]."""
        return abs(self.imag) / (2.0 * math.pi)

    @property
    def damping_ratio(self) -> float:
        """-Re lambda / |lambda| [-] (negative when unstable; 0 for lambda = 0)."""
        mag = abs(self.eigenvalue)
        return -self.real / mag if mag > 0 else 0.0

    @property
    def unstable(self) -> bool:
        return self.real > ZERO_TOL

    @property
    def dominant_dof(self) -> str:
        return DOFS[int(np.argmax(self.magnitude))]

    def shape(self) -> dict:
        """{dof: {"magnitude": ..., "phase_deg": ...}} (the modes.json form)."""
        return {d: {"magnitude": float(m), "phase_deg": float(ph)}
                for d, m, ph in zip(DOFS, self.magnitude, self.phase_deg)}


@dataclass(frozen=True)
class ModePoint:
    """All 14 modes at one operating point (least stable first)."""

    F: float
    rpm: float
    modes: List[Mode]
    #: the linings stick (0 rpm, F > 0): the stuck brake's 10 modes, y1 and y2 held
    stuck: bool = False

    @property
    def least_stable(self) -> Mode:
        return self.modes[0]

    @property
    def n_unstable(self) -> int:
        return sum(m.unstable for m in self.modes)

    @property
    def growth_rate(self) -> float:
        return self.modes[0].real

    @property
    def frequency(self) -> float:
        """Frequency of the least stable mode [Hz] (the FMU's unstable_frequency)."""
        return self.modes[0].frequency


def shape_of(vector: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(magnitude, phase [deg]) of the displacement half of a 14-state vector, relative to
    its largest DOF."""
    q = np.asarray(vector, dtype=complex)[:len(DOFS)]
    k = int(np.argmax(np.abs(q)))
    ref = q[k]
    if ref == 0:
        return np.zeros(len(DOFS)), np.zeros(len(DOFS))
    rel = q / ref
    mag = np.abs(rel)
    mag[mag < SHAPE_ZERO] = 0.0  # round-off of a DOF the mode does not move
    phase = np.degrees(np.angle(rel))
    phase[mag == 0] = 0.0
    return mag, phase


def eig(F: float, rpm: float, p: Parameters) -> tuple[np.ndarray, np.ndarray]:
    """(eigenvalues, right eigenvectors as 14-state columns) of the linearization at (F [N],
    rpm), least stable first, by the one rule of harness.analysis.linear.state_matrix: at
    0 rpm with F > 0 the linings stick and the stuck brake's 10 eigenvalues are given, their
    vectors zero on the held DOFs (y1, y2)."""
    A, idx, _ = linear.state_matrix(F, rpm, p)
    if not np.all(np.isfinite(A)):
        raise UsageError(f"no linearization at {F:g} N, {rpm:g} rpm: the friction slope is "
                         f"unbounded there (delta = {p.delta:g} < 1 at zero speed); give a disc "
                         "speed > 0")
    lam, Vs = np.linalg.eig(A)
    V = np.zeros((2 * len(DOFS), lam.size), dtype=complex)
    V[list(idx), :] = Vs
    order = np.lexsort((-lam.imag, -lam.real))
    return lam[order], V[:, order]


def analyse(F: float, rpm: float, p: Parameters) -> ModePoint:
    """All modes at clamp force F [N] and disc speed rpm for the brake p: 14 while sliding,
    10 when the linings stick (0 rpm, F > 0; ModePoint.stuck)."""
    from discbrake7dof.stability import is_stuck

    lam, V = eig(F, rpm, p)
    modes = []
    for k in range(lam.size):
        v = V[:, k] / np.linalg.norm(V[:, k])
        mag, ph = shape_of(v)
        modes.append(Mode(complex(lam[k]), v, mag, ph))
    return ModePoint(float(F), float(rpm), modes, is_stuck(float(F), float(rpm) * RPM))


def sweep(forces: Sequence[float], speeds: Sequence[float], p: Parameters) -> List[ModePoint]:
    """analyse at every (force, speed) pair of the grid, speeds outer, forces inner."""
    return [analyse(f, v, p) for v in speeds for f in forces]


def least_stable_point(points: Sequence[ModePoint]) -> ModePoint:
    """The point whose least stable mode has the largest real part."""
    return max(points, key=lambda pt: pt.growth_rate)


def animation_frames(mode: Mode, n_frames: int = 24, cycles: float = 1.0) -> np.ndarray:
    """(n_frames, 7) displacements Re(shape * exp(i 2 pi cycles k / n_frames)) of a mode,
    relative to its largest DOF (amplitude 1): one period of the motion."""
    rel = mode.magnitude * np.exp(1j * np.radians(mode.phase_deg))
    t = np.arange(n_frames) / n_frames * 2.0 * np.pi * cycles
    return np.real(rel[None, :] * np.exp(1j * t)[:, None])
