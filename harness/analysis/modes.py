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
from typing import List, Optional, Sequence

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


# --------------------------------------------------------------------------- mode tracking
#
# Each mode followed across a one-dimensional sweep (clamp force or disc speed): at every
# pair of consecutive points the modes (one of each conjugate pair, Im >= 0) are matched by
# the modal assurance criterion of their shapes, MAC(u, v) = |u^H v|^2 / (|u|^2 |v|^2) (1: the
# same shape, 0: orthogonal), maximizing the total MAC by the Hungarian assignment
# (scipy.optimize.linear_sum_assignment on 1 - MAC). A coalescence (mode-coupling
# instability, "flutter") is two tracked modes whose frequencies approach each other and
# merge where one of them turns unstable, their real parts then splitting; the paper's
# brake turns unstable by the Stribeck law's negative damping instead (one mode, its
# frequency unchanged), which the tracking tells apart.
#
# Two modes can couple only through coordinates they both move: the partner of a
# coalescence is sought among the modes whose shapes overlap the mode's (overlap below, at
# both points around the crossing). In this model the tangential block (y1, y2, yc) and the
# normal block (x1, x2, xc, xd) are decoupled, so a y mode and an x mode never partner, however
# close their frequencies. And a split or an approach is a change larger than EIG_TOL times
# the eigenvalues' magnitude, never a difference of round-off.

#: relative frequency gap |f_i - f_j| / mean below which two modes count as merged [-]
COALESCENCE_GAP = 0.02
#: shape overlap (see overlap) below which two modes share no degree of freedom [-]: the
#: decoupled x and y blocks of the model give 1e-14 (round-off), a shared DOF moved by 0.1 %
#: of the largest gives 1e-3
SHARED_DOF_MIN = 1e-6
#: a change of a real part (split) [1/s] or of a relative frequency gap (approach) [-]
#: smaller than this times |lambda| [1/s] (resp. 1) is round-off: eigenvalues of a 14 x 14
#: Jacobian carry about 1e-13 |lambda| of it, 1.5e-8 near a defective (merged) pair
EIG_TOL = 1e-6
#: MAC below which a match between consecutive points is called doubtful (refine the sweep)
MAC_DOUBTFUL = 0.9


def mac(u: np.ndarray, v: np.ndarray) -> float:
    """Modal assurance criterion of two (complex) shapes: |u^H v|^2 / ((u^H u)(v^H v))."""
    u = np.asarray(u, dtype=complex)
    v = np.asarray(v, dtype=complex)
    den = float(np.vdot(u, u).real * np.vdot(v, v).real)
    return float(abs(np.vdot(u, v)) ** 2 / den) if den > 0 else 0.0


def overlap(u: np.ndarray, v: np.ndarray) -> float:
    """How far two shapes move the same degrees of freedom [-]: sum_j |u_j| |v_j| / (|u| |v|),
    1 for equal magnitudes on the same DOFs, 0 when no DOF moved by one is moved by the other
    (unlike the MAC, blind to phase: an in-phase and an anti-phase lining mode share y1, y2)."""
    a = np.abs(np.asarray(u, dtype=complex))
    b = np.abs(np.asarray(v, dtype=complex))
    den = float(np.linalg.norm(a) * np.linalg.norm(b))
    return float(a @ b / den) if den > 0 else 0.0


def mac_matrix(U: Sequence[np.ndarray], V: Sequence[np.ndarray]) -> np.ndarray:
    """MAC of every shape of U (rows) with every shape of V (columns)."""
    return np.array([[mac(u, v) for v in V] for u in U]).reshape(len(U), len(V))


@dataclass
class Track:
    """One mode followed along the sweep: its eigenvalue at every point (nan where it is not
    there: a stuck point, or before it appears / after it ends) and the MAC of its match
    with the previous point (nan at its first point); shapes: its displacement shape over
    DOFS at every point ((n, 7), nan where it is not there), or None for a track built from
    eigenvalues alone, whose partners are then judged by frequency only."""

    number: int
    eigenvalues: np.ndarray
    mac: np.ndarray
    shapes: Optional[np.ndarray] = None

    @property
    def real(self) -> np.ndarray:
        return self.eigenvalues.real

    @property
    def frequency(self) -> np.ndarray:
        """[Hz] (nan where the mode is not there)"""
        f = np.abs(self.eigenvalues.imag) / (2.0 * math.pi)
        return np.where(np.isnan(self.eigenvalues.real), np.nan, f)

    @property
    def unstable(self) -> np.ndarray:
        return np.nan_to_num(self.real, nan=-np.inf) > ZERO_TOL

    def label(self) -> str:
        f = self.frequency[np.isfinite(self.frequency)]
        return f"mode {self.number} ({f[0]:.0f} Hz)" if f.size else f"mode {self.number}"


@dataclass(frozen=True)
class Onset:
    """A tracked mode turning unstable between points k - 1 and k of the sweep, at `value`
    of the swept variable (linear interpolation of its real part), `frequency` [Hz] there,
    unstable above `value` or below it; partner: of the tracks that share its degrees of
    freedom (overlap >= SHARED_DOF_MIN at both points around the crossing), the one whose
    frequency is closest there, `gap` their relative frequency gap [-] at the onset and
    `gap_before` at the far end of the stable side of the sweep; coalescence: the two
    frequencies have merged there (gap < COALESCENCE_GAP, and closer than before by more
    than EIG_TOL) and the real parts split after it (the unstable one rising, the partner
    falling, each by more than EIG_TOL |lambda|)."""

    track: int
    index: int
    value: float
    frequency: float
    partner: Optional[int]
    gap: float
    gap_before: float
    coalescence: bool
    above: bool = True  #: unstable above `value` (else below it)


@dataclass
class Tracking:
    """The modes of a sweep followed by MAC (track) with their onsets of instability."""

    variable: str                 # "force" [N] or "rpm"
    values: np.ndarray
    tracks: List[Track]
    onsets: List[Onset]
    points: List[ModePoint]

    @property
    def min_mac(self) -> float:
        """The worst match of the sweep (1: every mode kept its shape exactly)."""
        m = [x for t in self.tracks for x in t.mac if np.isfinite(x)]
        return float(min(m)) if m else 1.0

    @property
    def coalescences(self) -> List[Onset]:
        return [o for o in self.onsets if o.coalescence]

    def unstable_rows(self) -> List[tuple]:
        """(point index, track number, Mode) of every unstable mode (Im >= 0 of each pair) at
        every point of the sweep."""
        rows = []
        for k, pt in enumerate(self.points):
            for t in self.tracks:
                if t.unstable[k]:
                    lam = t.eigenvalues[k]
                    m = min((m for m in pt.modes if m.imag >= 0),
                            key=lambda m: abs(m.eigenvalue - lam))
                    rows.append((k, t.number, m))
        return rows


def _upper(pt: ModePoint) -> List[Mode]:
    """One mode of each conjugate pair (Im >= 0; a real eigenvalue counts once)."""
    return [m for m in pt.modes if m.imag >= 0]


def track(points: Sequence[ModePoint], values: Sequence[float], variable: str) -> Tracking:
    """Follow every mode along a one-dimensional sweep (points in the order of `values` of
    the swept variable, "force" [N] or "rpm") by MAC and the Hungarian assignment (see
    above). Stuck points (0 rpm) have other modes (10 states): they are left out of the
    tracks (nan), the match bridging them."""
    from scipy.optimize import linear_sum_assignment

    values = np.asarray(values, dtype=float)
    if len(points) != values.size or values.size < 2:
        raise UsageError("mode tracking needs a sweep of at least 2 points along one variable")
    n = len(points)
    tracks: List[Track] = []
    last: List[tuple] = []  # (track, shape) at the last sliding point
    for k, pt in enumerate(points):
        if pt.stuck:
            continue
        modes = _upper(pt)
        shapes = [m.vector[:len(DOFS)] for m in modes]
        assigned = {}
        if last:
            M_ = mac_matrix([s for _, s in last], shapes)
            rows, cols = linear_sum_assignment(1.0 - M_)
            for r, c in zip(rows, cols):
                assigned[c] = (last[r][0], M_[r, c])
        new_last = []
        for c, m in enumerate(modes):
            if c in assigned:
                t, q = assigned[c]
                t.mac[k] = q
            else:
                t = Track(len(tracks), np.full(n, np.nan, dtype=complex), np.full(n, np.nan),
                          np.full((n, len(DOFS)), np.nan, dtype=complex))
                tracks.append(t)
            t.eigenvalues[k] = m.eigenvalue
            t.shapes[k] = shapes[c]
            new_last.append((t, shapes[c]))
        last = new_last
    # number the tracks by frequency at their first point (mode 0 the lowest)
    tracks.sort(key=lambda t: t.frequency[np.isfinite(t.frequency)][0])
    for i, t in enumerate(tracks):
        t.number = i
    return Tracking(variable, values, tracks, _onsets(tracks, values), list(points))


def _gap(a: float, b: float) -> float:
    return abs(a - b) / (0.5 * (a + b)) if a + b > 0 else math.inf


def _onsets(tracks: List[Track], x: np.ndarray) -> List[Onset]:
    """Every crossing of a track's real part through ZERO_TOL between consecutive points,
    either way: unstable above the crossing (above=True; e.g. a rising clamp force) or below
    it (e.g. a falling disc speed)."""
    out = []
    for t in tracks:
        re = t.real
        for k in range(1, x.size):
            if not (np.isfinite(re[k - 1]) and np.isfinite(re[k])):
                continue
            up = re[k - 1] <= ZERO_TOL < re[k]
            down = re[k - 1] > ZERO_TOL >= re[k]
            if up or down:
                w = (ZERO_TOL - re[k - 1]) / (re[k] - re[k - 1])
                value = float(x[k - 1] + w * (x[k] - x[k - 1]))
                f_on = float(t.frequency[k - 1] + w * (t.frequency[k] - t.frequency[k - 1]))
                out.append(_classify(t, tracks, k, value, f_on, above=up))
    return sorted(out, key=lambda o: o.value)


def _classify(t: Track, tracks: List[Track], k: int, value: float, f_on: float,
              above: bool) -> Onset:
    """The onset of t between points k - 1 and k, with its partner and whether it is a
    coalescence (see Onset); the stable side is below the crossing when `above`."""
    others = [o for o in tracks if o is not t and np.isfinite(o.frequency[k])
              and np.isfinite(o.frequency[k - 1]) and _shares_dofs(t, o, (k - 1, k))]
    if not others:
        return Onset(t.number, k, value, f_on, None, math.inf, math.inf, False, above)
    partner = min(others, key=lambda o: _gap(t.frequency[k], o.frequency[k]))
    gap = min(_gap(t.frequency[k], partner.frequency[k]),
              _gap(t.frequency[k - 1], partner.frequency[k - 1]))
    both = np.flatnonzero(np.isfinite(t.frequency) & np.isfinite(partner.frequency))
    # the far end of the stable side, and the unstable side in the sweep's direction away
    far = int(both[0]) if above else int(both[-1])
    gap_before = _gap(t.frequency[far], partner.frequency[far])
    side = [j for j in both if (j >= k if above else j <= k - 1)]
    if not above:
        side = side[::-1]
    split = False
    if len(side) >= 2:
        ends = [side[0], side[-1]]
        tol = EIG_TOL * float(np.max(np.abs(np.concatenate(
            [t.eigenvalues[ends], partner.eigenvalues[ends]]))))
        split = (t.real[side[-1]] - t.real[side[0]] > tol
                 and partner.real[side[-1]] - partner.real[side[0]] < -tol)
    merged = gap < COALESCENCE_GAP and gap < gap_before - EIG_TOL
    return Onset(t.number, k, value, f_on, partner.number, float(gap), float(gap_before),
                 bool(merged and split), above)


def _shares_dofs(t: Track, o: Track, at: Sequence[int]) -> bool:
    """Whether tracks t and o move common degrees of freedom (overlap >= SHARED_DOF_MIN) at
    every point of `at`; True when either track carries no shapes (frequency only)."""
    if t.shapes is None or o.shapes is None:
        return True
    return all(overlap(t.shapes[j], o.shapes[j]) >= SHARED_DOF_MIN for j in at)
