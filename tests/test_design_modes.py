"""Fast, FMU-free tests of harness.analysis.modes (issue 23 s.7: the design suite under mutmut).

Every expectation is worked out from the definitions, not copied from the code: A v = lambda v
for every mode (and the stuck brake's 10x10 matrix at 0 rpm), the frequency |Im lambda| / 2 pi
in Hz, the damping ratio -Re lambda / |lambda|, the least stable point is the point with the
largest growth rate, the MAC of two shapes |u^H v|^2 / (|u|^2 |v|^2) (conjugated), the motion of
a mode x_j(t) = |phi_j| cos(2 pi t + arg phi_j), and onsets of instability interpolated where
a tracked real part crosses ZERO_TOL.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from discbrake7dof import physics
from discbrake7dof.physics import DEFAULT, RPM
from harness.analysis import linear
from harness.analysis import modes as M
from harness.analysis.linear import ZERO_TOL
from harness.errors import UsageError

#: an asymmetric brake (m1 != m2, delta != 1), so that no lining symmetry hides a slip
ASYM = DEFAULT.with_values(m1=DEFAULT.m1 * 0.8, m2=DEFAULT.m1 * 1.3, delta=1.3,
                           k2=DEFAULT.k2 * 1.2).validated()
Y1, Y2, YC = 0, 1, 2


# --------------------------------------------------------------------------- Mode, ModePoint

def _mode(lam, q=None):
    """A Mode of eigenvalue lam and displacement shape q (velocities lam q)."""
    q = np.zeros(7, dtype=complex) if q is None else np.asarray(q, dtype=complex)
    v = np.concatenate([q, lam * q])
    n = np.linalg.norm(v)
    v = v / n if n > 0 else v
    mag, ph = M.shape_of(v)
    return M.Mode(complex(lam), v, mag, ph)


def test_frequency_is_in_hz_and_the_damping_ratio_is_minus_re_over_modulus():
    # an oscillator of 50 Hz with 3 % damping: lambda = -zeta w0 + i w0 sqrt(1 - zeta^2)
    w0, zeta = 2 * math.pi * 50.0, 0.03
    lam = complex(-zeta * w0, w0 * math.sqrt(1 - zeta ** 2))
    for s in (lam, lam.conjugate()):
        m = _mode(s, [1, 0, 0, 0, 0, 0, 0])
        assert m.real == -zeta * w0 and m.imag == s.imag
        assert m.frequency == pytest.approx(50.0 * math.sqrt(1 - zeta ** 2), rel=1e-12)  # Hz
        assert m.damping_ratio == pytest.approx(zeta, rel=1e-12)
        assert not m.unstable
    # unstable: negative damping ratio
    m = _mode(complex(5.0, 2 * math.pi * 80.0), [0, 0, 1, 0, 0, 0, 0])
    assert m.unstable and m.damping_ratio == pytest.approx(-5.0 / abs(m.eigenvalue))
    assert m.dominant_dof == "yc"
    # lambda = 0: no division by zero, ratio 0
    z = _mode(0j, [0, 1, 0, 0, 0, 0, 0])
    assert z.damping_ratio == 0.0 and z.frequency == 0.0 and not z.unstable


def test_unstable_is_the_fmus_threshold_zero_tol():
    assert not _mode(complex(ZERO_TOL, 1.0)).unstable
    assert _mode(complex(ZERO_TOL * 1.5, 1.0)).unstable
    assert not _mode(complex(-1.0, 1.0)).unstable


def test_shape_dict_has_every_dof_with_magnitude_and_phase():
    q = np.array([0.5j, -1.0, 0.0, 0.25, 0, 0, 0])
    m = _mode(complex(-1, 100), q)
    sh = m.shape()
    assert list(sh) == list(M.DOFS)
    assert sh["y2"] == {"magnitude": 1.0, "phase_deg": 0.0}
    # y1 = 0.5 i relative to y2 = -1: -0.5 i, magnitude 0.5, phase -90 deg
    assert sh["y1"]["magnitude"] == pytest.approx(0.5) and sh["y1"]["phase_deg"] == pytest.approx(-90.0)
    assert sh["x1"]["magnitude"] == pytest.approx(0.25) and abs(sh["x1"]["phase_deg"]) == pytest.approx(180.0)
    assert sh["yc"] == {"magnitude": 0.0, "phase_deg": 0.0}
    assert all(type(d["magnitude"]) is float and type(d["phase_deg"]) is float for d in sh.values())
    assert m.dominant_dof == "y2"


def test_shape_of_is_relative_to_the_largest_displacement_and_ignores_velocities():
    v = np.zeros(14, dtype=complex)
    v[:7] = [1e-14, 2j, -1.0, 0, 0, 0, 0]
    v[7:] = 100.0  # velocities larger than any displacement: not part of the shape
    mag, ph = M.shape_of(v)
    assert mag.shape == (7,) and ph.shape == (7,)
    assert mag[1] == 1.0 and ph[1] == 0.0
    assert mag[2] == pytest.approx(0.5) and ph[2] == pytest.approx(90.0)  # -1 / 2i = 0.5 i
    # 1e-14 / 2 = 5e-15 relative: round-off, shown as 0 with phase 0
    assert mag[0] == 0.0 and ph[0] == 0.0
    # just above SHAPE_ZERO it is kept, with its phase
    v[0] = 2 * 2e-12j
    mag, ph = M.shape_of(v)
    assert mag[0] == pytest.approx(2e-12) and ph[0] == pytest.approx(0.0, abs=1e-9)
    v[0] = -2 * 2e-12
    mag, ph = M.shape_of(v)
    assert ph[0] == pytest.approx(90.0)
    # a vector that does not move any DOF
    z = np.zeros(14, dtype=complex)
    z[9] = 1.0
    mag, ph = M.shape_of(z)
    assert np.all(mag == 0) and np.all(ph == 0) and mag.shape == (7,)


def test_mode_point_summaries_are_those_of_its_least_stable_mode():
    a = _mode(complex(3.0, 2 * math.pi * 77.0), [1, 1, 1, 0, 0, 0, 0])
    b = _mode(complex(-2.0, 2 * math.pi * 200.0), [0, 0, 0, 1, 0, 0, 0])
    c = _mode(complex(1e-3, 2 * math.pi * 10.0), [0, 0, 0, 0, 1, 0, 0])
    pt = M.ModePoint(700.0, 30.0, [a, c, b])
    assert pt.least_stable is a and pt.growth_rate == 3.0
    assert pt.frequency == pytest.approx(77.0)
    assert pt.n_unstable == 2 and pt.stuck is False


# --------------------------------------------------------------------------- eig / analyse

@pytest.mark.parametrize("F,rpm", [(1000.0, 150.0), (400.0, 12.0), (0.0, 0.0)])
@pytest.mark.parametrize("p", [DEFAULT, ASYM], ids=["paper", "asym"])
def test_every_mode_is_an_eigenpair_of_the_jacobian_ordered_least_stable_first(p, F, rpm):
    A = np.array(physics.jacobian(F, rpm * RPM, p))
    lam, V = M.eig(F, rpm, p)
    assert lam.shape == (14,) and V.shape == (14, 14)
    for k in range(14):
        assert np.linalg.norm(A @ V[:, k] - lam[k] * V[:, k]) <= 1e-9 * np.linalg.norm(A, 2)
    # real parts descending; of a conjugate pair the positive imaginary part first
    assert np.all(np.diff(lam.real) <= 0)
    for k in range(13):
        if lam[k].real == lam[k + 1].real:
            assert lam[k].imag >= lam[k + 1].imag
    pairs = [k for k in range(13) if abs(lam[k] - lam[k + 1].conjugate()) < 1e-9 * abs(lam[k])
             and lam[k].imag != 0]
    assert pairs and all(lam[k].imag > 0 for k in pairs)
    pt = M.analyse(F, rpm, p)
    assert pt.F == F and pt.rpm == rpm and type(pt.F) is float and type(pt.rpm) is float
    assert not pt.stuck and len(pt.modes) == 14
    for m, l in zip(pt.modes, lam):
        assert m.eigenvalue == l
        assert np.linalg.norm(m.vector) == pytest.approx(1.0, rel=1e-12)
        assert np.linalg.norm(A @ m.vector - m.eigenvalue * m.vector) <= 1e-9 * np.linalg.norm(A, 2)
    s = linear.spectrum(F, rpm, p)
    assert pt.growth_rate == pytest.approx(s.growth_rate, abs=1e-9)
    assert pt.frequency == pytest.approx(s.frequency, abs=1e-9)
    assert pt.n_unstable == s.n_unstable


@pytest.mark.parametrize("p", [DEFAULT, ASYM], ids=["paper", "asym"])
def test_at_zero_rpm_with_a_clamp_force_the_stuck_brake_s_ten_modes(p):
    F = 800.0
    lam, V = M.eig(F, 0.0, p)
    assert lam.shape == (10,) and V.shape == (14, 10)
    # the held DOFs y1, y2 (and their velocities) do not move
    assert np.all(V[[0, 1, 7, 8], :] == 0)
    S = linear.stuck_matrix(F, p)
    keep = list(linear.STUCK_COORDINATES) + [7 + k for k in linear.STUCK_COORDINATES]
    for k in range(10):
        v = V[keep, k]
        assert np.linalg.norm(S @ v - lam[k] * v) <= 1e-9 * np.linalg.norm(S, 2)
        assert np.linalg.norm(v) == pytest.approx(1.0)
    assert np.all(np.diff(lam.real) <= 0)
    pt = M.analyse(F, 0.0, p)
    assert pt.stuck and len(pt.modes) == 10
    assert all(m.magnitude[Y1] == 0 and m.magnitude[Y2] == 0 for m in pt.modes)
    assert sorted(np.round(np.sort_complex([m.eigenvalue for m in pt.modes]), 6)) == sorted(
        np.round(np.sort_complex(linear.stuck_eigenvalues(F, p)), 6))
    # without a clamp force the disc at rest is a sliding limit, not the stuck brake
    assert not M.analyse(0.0, 0.0, p).stuck


def test_no_linearization_where_the_friction_slope_is_unbounded_is_a_usage_error():
    """delta < 1 and a disc speed that underflows to zero slip: A is not finite."""
    p = DEFAULT.with_values(delta=0.5).validated()
    rpm = 5e-323
    assert not np.all(np.isfinite(linear.state_matrix(1000.0, rpm, p)[0]))
    with pytest.raises(UsageError) as e:
        M.eig(1000.0, rpm, p)
    msg = str(e.value)
    assert msg.startswith("no linearization at 1000 N, ")
    assert "delta = 0.5 < 1" in msg and "give a disc speed > 0" in msg
    with pytest.raises(UsageError):
        M.analyse(1000.0, rpm, p)


def test_sweep_is_speeds_outer_forces_inner():
    pts = M.sweep([300.0, 900.0], [20.0, 60.0, 140.0], DEFAULT)
    assert [(pt.F, pt.rpm) for pt in pts] == [(f, v) for v in (20.0, 60.0, 140.0) for f in (300.0, 900.0)]
    for pt in pts:
        assert pt.growth_rate == pytest.approx(linear.growth_rate(pt.F, pt.rpm, DEFAULT), abs=1e-9)


def test_the_least_stable_point_is_the_one_with_the_largest_growth_rate():
    forces, speeds = [300.0, 700.0, 1200.0], [10.0, 50.0, 150.0]
    pts = M.sweep(forces, speeds, DEFAULT)
    g = [linear.growth_rate(pt.F, pt.rpm, DEFAULT) for pt in pts]
    worst = M.least_stable_point(pts)
    assert worst.growth_rate == pytest.approx(max(g), abs=1e-12)
    assert worst.growth_rate > min(g) + 1.0  # the sweep has distinct points
    assert all(worst.growth_rate >= pt.growth_rate for pt in pts)
    # whatever the order of the points
    assert M.least_stable_point(pts[::-1]) is worst


# --------------------------------------------------------------------------- animation

def test_animation_frames_are_one_period_of_the_mode_s_motion():
    q = np.array([1.0, 0.5 * np.exp(1j * 0.7), 0, 0.2j, 0, 0, 0])
    m = _mode(complex(-1.0, 2 * math.pi * 77.0), q)
    n = 16
    fr = M.animation_frames(m, n_frames=n)
    assert fr.shape == (n, 7)
    t = np.arange(n) / n  # periods
    for j in range(7):
        expect = m.magnitude[j] * np.cos(2 * math.pi * t + np.radians(m.phase_deg[j]))
        assert np.allclose(fr[:, j], expect, atol=1e-12)
    # the largest DOF has amplitude 1 and starts at its maximum
    assert fr[0, 0] == pytest.approx(1.0) and np.abs(fr).max() == pytest.approx(1.0)
    # two cycles over the frames: twice the angle per frame
    fr2 = M.animation_frames(m, n_frames=n, cycles=2.0)
    assert np.allclose(fr2[: n // 2], fr[::2], atol=1e-12)
    assert M.animation_frames(m).shape == (24, 7)


# --------------------------------------------------------------------------- MAC

def test_mac_is_one_for_the_same_shape_up_to_a_complex_factor_and_zero_for_orthogonal():
    u = np.array([1.0, 2j, -0.5, 0, 0, 0, 0])
    assert M.mac(u, u) == pytest.approx(1.0)
    assert M.mac(u, (3 - 4j) * u) == pytest.approx(1.0)
    # conjugated inner product: [1, i] and [1, -i] are orthogonal (unconjugated they are not)
    assert M.mac([1, 1j], [1, -1j]) == pytest.approx(0.0, abs=1e-15)
    assert M.mac([1, 1j], [1, 1j]) == pytest.approx(1.0)
    # |u^H v|^2 / (|u|^2 |v|^2) for [1, 0] and [1, 1]: 1 / 2
    assert M.mac([1, 0], [1, 1]) == pytest.approx(0.5)
    assert M.mac([2, 0], [3, 3]) == pytest.approx(0.5)
    assert M.mac([1, 1j], [1, 0]) == pytest.approx(0.5)
    # symmetric, and 0 (not nan) with a zero shape
    w = np.array([0.3, -1j, 2.0, 0, 1, 0, 0])
    assert M.mac(u, w) == pytest.approx(M.mac(w, u))
    assert M.mac(np.zeros(3), [1, 2, 3]) == 0.0 and M.mac([1, 2, 3], np.zeros(3)) == 0.0
    assert type(M.mac(u, w)) is float


def test_mac_matrix_is_every_row_shape_against_every_column_shape():
    U = [np.array([1, 0, 0]), np.array([0, 1, 0])]
    V = [np.array([1, 1, 0]), np.array([0, 0, 1]), np.array([0, 1j, 0])]
    X = M.mac_matrix(U, V)
    assert X.shape == (2, 3)
    assert X == pytest.approx(np.array([[0.5, 0, 0], [0.5, 0, 1.0]]))
    assert M.mac_matrix([], V).shape == (0, 3)


# --------------------------------------------------------------------------- tracking

def _track(eigs, number=0, macs=None):
    e = np.asarray(eigs, dtype=complex)
    return M.Track(number, e, np.full(e.size, np.nan) if macs is None else np.asarray(macs, float))


def test_track_frequency_in_hz_nan_where_absent_and_unstable_above_zero_tol():
    w = 2 * math.pi * 60.0
    t = _track([complex(-1, w), complex(np.nan, np.nan), complex(2 * ZERO_TOL, -w), complex(ZERO_TOL, w)], 3)
    f = t.frequency
    assert f[0] == pytest.approx(60.0) and np.isnan(f[1]) and f[2] == pytest.approx(60.0)
    assert list(t.unstable) == [False, False, True, False]
    assert t.label() == "mode 3 (60 Hz)"
    assert _track([complex(np.nan, np.nan)] * 2, 5).label() == "mode 5"
    # the label's frequency is the first point where the mode is there
    t2 = _track([complex(np.nan, np.nan), complex(-1, 2 * math.pi * 120.4), complex(-1, 2 * math.pi * 200)], 1)
    assert t2.label() == "mode 1 (120 Hz)"


def test_gap_is_relative_to_the_mean_frequency():
    assert M._gap(100.0, 90.0) == pytest.approx(10.0 / 95.0)
    assert M._gap(90.0, 100.0) == pytest.approx(10.0 / 95.0)
    assert M._gap(0.0, 0.0) == math.inf
    assert M._gap(5.0, -5.0) == math.inf


def test_track_needs_at_least_two_points_matching_the_values():
    pt = M.analyse(700.0, 50.0, DEFAULT)
    with pytest.raises(UsageError, match="at least 2 points"):
        M.track([pt], [700.0], "force")
    with pytest.raises(UsageError, match="at least 2 points"):
        M.track([pt, pt], [700.0], "force")
    tr = M.track([pt, pt], [700.0, 700.0], "force")
    assert tr.variable == "force" and tr.values.dtype == float


def test_a_force_sweep_of_the_paper_is_tracked_numbered_by_frequency_with_its_onset():
    """150 rpm, 600..1000 N: 7 tracks (one per conjugate pair), numbered by frequency, the
    one unstable pair's onset where the growth rate crosses zero (the critical force)."""
    from harness.analysis import boundary

    forces = np.linspace(600.0, 1000.0, 9)
    pts = [M.analyse(f, 150.0, DEFAULT) for f in forces]
    tr = M.track(pts, forces, "force")
    assert len(tr.tracks) == 7 and tr.points == pts
    f0 = [t.frequency[0] for t in tr.tracks]
    assert f0 == sorted(f0) and [t.number for t in tr.tracks] == list(range(7))
    for t in tr.tracks:
        assert np.all(np.isfinite(t.eigenvalues)) and np.isnan(t.mac[0])
        assert np.all(t.mac[1:] > 0.999) and np.all(t.mac[1:] <= 1.0 + 1e-12)
        assert np.all(t.eigenvalues.imag >= 0)
    assert tr.min_mac == pytest.approx(min(x for t in tr.tracks for x in t.mac[1:]))
    # each track at each point is one of that point's eigenvalues
    for k, pt in enumerate(pts):
        lam = {m.eigenvalue for m in pt.modes}
        assert all(t.eigenvalues[k] in lam for t in tr.tracks)
    fc = boundary.critical_force(150.0, p=DEFAULT)
    (on,) = tr.onsets
    assert on.above and on.value == pytest.approx(fc, rel=2e-3)
    assert forces[on.index - 1] < fc < forces[on.index]
    t = tr.tracks[on.track]
    assert t.real[on.index - 1] <= ZERO_TOL < t.real[on.index]
    assert on.frequency == pytest.approx(77.4, abs=0.2)
    assert not on.coalescence and tr.coalescences == []
    # the unstable table: the unstable track at every point above the onset, with its mode
    rows = tr.unstable_rows()
    assert [k for k, _, _ in rows] == [k for k in range(9) if forces[k] > fc]
    for k, number, mode in rows:
        assert number == on.track and mode.unstable and mode.imag >= 0
        assert mode.eigenvalue == tr.tracks[number].eigenvalues[k]
        assert mode in pts[k].modes


def test_a_speed_sweep_through_the_stuck_point_bridges_it():
    speeds = np.array([20.0, 0.0, 20.0, 40.0])
    pts = [M.analyse(900.0, v, DEFAULT) for v in speeds]
    tr = M.track(pts, speeds, "rpm")
    assert len(tr.tracks) == 7
    for t in tr.tracks:
        assert np.isnan(t.eigenvalues[1]) and np.isnan(t.frequency[1])
        assert np.all(np.isfinite(t.eigenvalues[[0, 2, 3]]))
        # the same brake at the same point after the stuck one: the same mode, MAC 1
        assert t.eigenvalues[2] == t.eigenvalues[0] and t.mac[2] == pytest.approx(1.0)
    assert not any(t.unstable[1] for t in tr.tracks)


def test_a_track_appears_where_a_new_mode_appears():
    """A point with one more mode than the last: the extra mode opens a new track (nan before)."""
    a = _mode(complex(-1, 2 * math.pi * 50), [1, 0, 0, 0, 0, 0, 0])
    b = _mode(complex(-1, 2 * math.pi * 90), [0, 1, 0, 0, 0, 0, 0])
    b2 = _mode(complex(-2, 2 * math.pi * 91), [0, 1, 0.01, 0, 0, 0, 0])
    conj = _mode(complex(-1, -2 * math.pi * 50), [1, 0, 0, 0, 0, 0, 0])
    p0 = M.ModePoint(0.0, 1.0, [b, conj])
    p1 = M.ModePoint(1.0, 1.0, [a, b2])
    tr = M.track([p0, p1], [0.0, 1.0], "x")
    assert len(tr.tracks) == 2
    t90, t50 = sorted(tr.tracks, key=lambda t: -np.nanmax(t.frequency))
    assert t90.eigenvalues[1] == b2.eigenvalue and t90.mac[1] == pytest.approx(M.mac(b.vector[:7], b2.vector[:7]))
    # the 50 Hz mode appears at point 1: nan at point 0 (the negative-Im one is not tracked)
    assert np.isnan(t50.eigenvalues[0]) and t50.eigenvalues[1] == a.eigenvalue
    # numbered by the frequency at the first point where each is there, lowest first
    assert t50.number == 0 and t90.number == 1


def test_unstable_rows_pick_the_point_s_mode_nearest_the_track():
    w = 2 * math.pi * 70.0
    m1 = _mode(complex(4.0, w), [1, 0, 0, 0, 0, 0, 0])
    m1c = _mode(complex(4.0, -w), [1, 0, 0, 0, 0, 0, 0])
    m2 = _mode(complex(3.9, w + 1.0), [0, 1, 0, 0, 0, 0, 0])
    pt = M.ModePoint(0.0, 1.0, [m1, m2, m1c])
    t = _track([complex(4.0, w)], 0)
    tr = M.Tracking("x", np.array([0.0]), [t], [], [pt])
    ((k, number, mode),) = tr.unstable_rows()
    assert (k, number) == (0, 0) and mode is m1
    assert tr.min_mac == 1.0  # no match at all: nothing doubtful


# --------------------------------------------------------------------------- onsets

def test_onsets_interpolate_the_crossing_of_zero_tol_either_way():
    x = np.array([0.0, 1.0, 2.0, 3.0])
    w0, w1 = 2 * math.pi * 100.0, 2 * math.pi * 110.0
    # real parts -1, -0.5, +1.5, -2.5: up between 1 and 2 (at 1.25), down between 2 and 3
    re = np.array([-1.0, -0.5, 1.5, -2.5])
    im = np.array([w0, w0, w1, w1])
    t = _track(re + 1j * im, 0)
    ons = M._onsets([t], x)
    assert len(ons) == 2
    up, down = ons
    w = (ZERO_TOL + 0.5) / 2.0
    assert up.above and up.index == 2 and up.value == pytest.approx(1.0 + w, rel=1e-12)
    assert up.frequency == pytest.approx(100.0 + w * 10.0, rel=1e-12)
    wd = (ZERO_TOL - 1.5) / (-4.0)
    assert not down.above and down.index == 3 and down.value == pytest.approx(2.0 + wd, rel=1e-12)
    assert down.frequency == pytest.approx(110.0, rel=1e-12)
    # alone: no partner, infinite gaps, no coalescence
    assert up.partner is None and up.gap == math.inf and up.gap_before == math.inf
    assert not up.coalescence
    # sorted by value whatever the order of the tracks
    t2 = _track(np.array([-1.0, -1.0, -1.0, 0.5]) + 1j * np.full(4, 2 * math.pi * 300.0), 1)
    vals = [o.value for o in M._onsets([t2, t], x)]
    assert vals == sorted(vals) and len(vals) == 3


def test_onsets_skip_pairs_with_a_missing_point_and_exactly_zero_tol_is_stable():
    x = np.array([0.0, 1.0, 2.0, 3.0])
    nan = complex(np.nan, np.nan)
    t = _track([complex(-1, 1), nan, complex(1, 1), complex(1, 1)], 0)
    assert M._onsets([t], x) == []  # the crossing straddles the missing point
    # exactly ZERO_TOL is stable: rising from it is an onset, falling onto it too
    t = _track([complex(ZERO_TOL, 1), complex(1.0, 1), complex(ZERO_TOL, 1), complex(ZERO_TOL, 1)], 0)
    ons = M._onsets([t], x)
    assert [(o.index, o.above) for o in ons] == [(1, True), (2, False)]
    assert ons[0].value == pytest.approx(0.0) and ons[1].value == pytest.approx(2.0)
    # values on a negative step: interpolated in the sweep's own coordinates
    xs = np.array([10.0, 8.0])
    (o,) = M._onsets([_track([complex(-1, 1), complex(3, 1)], 0)], xs)
    assert o.value == pytest.approx(10.0 - 2.0 * (1 + ZERO_TOL) / 4.0)


def _pair(fa, fb, ra, rb):
    """Two tracks of frequencies fa, fb [Hz] and real parts ra, rb along a sweep."""
    return (_track(np.asarray(ra) + 2j * math.pi * np.asarray(fa), 0),
            _track(np.asarray(rb) + 2j * math.pi * np.asarray(fb), 1))


def test_a_merge_with_split_real_parts_is_a_coalescence_and_without_either_it_is_not():
    x = np.arange(5.0)
    fa = [100.0, 99.0, 98.0, 97.5, 97.5]
    fb = [90.0, 94.0, 96.8, 97.5, 97.5]
    ra = [-1.0, -0.8, -0.2, 0.6, 1.2]   # rises through 0 between points 2 and 3
    rb = [-1.0, -1.2, -1.5, -2.2, -2.8]  # the partner falls
    a, b = _pair(fa, fb, ra, rb)
    (on,) = M._onsets([a, b], x)
    assert on.track == 0 and on.partner == 1 and on.above and on.index == 3
    # the gap: the smaller one of the two points around the crossing
    assert on.gap == pytest.approx(min(M._gap(97.5, 97.5), M._gap(98.0, 96.8)))
    assert on.gap_before == pytest.approx(M._gap(100.0, 90.0))  # the far end of the stable side
    assert on.coalescence
    assert M.Tracking("x", x, [a, b], [on], []).coalescences == [on]
    # the partner rising too (no split): not a coalescence
    a, b = _pair(fa, fb, ra, [-1.0, -1.2, -1.5, -1.0, -0.5])
    assert not M._onsets([a, b], x)[0].coalescence
    # the unstable one not rising on the unstable side: no split either
    a, b = _pair(fa, fb, [-1.0, -0.8, -0.2, 0.6, 0.6], rb)
    assert not M._onsets([a, b], x)[0].coalescence
    # frequencies 3 % apart at the onset: no merge
    a, b = _pair(fa, [90.0, 92.0, 94.0, 94.5, 94.5], ra, rb)
    o = M._onsets([a, b], x)[0]
    assert o.gap > M.COALESCENCE_GAP and not o.coalescence
    # already as close at the far end of the stable side: no approach, no coalescence
    a, b = _pair([97.5] * 5, [97.4] * 5, ra, rb)
    o = M._onsets([a, b], x)[0]
    assert o.gap < M.COALESCENCE_GAP and o.gap == pytest.approx(o.gap_before) and not o.coalescence
    # a one-point unstable side cannot show a split
    a, b = _pair(fa, fb, [-1.0, -0.8, -0.6, -0.2, 0.6], [-1.0, -1.2, -1.5, -2.2, -2.8])
    o = M._onsets([a, b], x)[0]
    assert o.index == 4 and not o.coalescence


def test_the_partner_is_the_nearest_frequency_and_a_falling_sweep_looks_the_other_way():
    x = np.arange(5.0)
    # unstable below the crossing (a falling disc speed): the stable side is at the high end
    fa = [97.5, 97.5, 98.0, 99.0, 100.0]
    fb = [97.5, 97.5, 96.8, 94.0, 90.0]
    ra = [1.2, 0.6, -0.2, -0.8, -1.0]
    rb = [-2.8, -2.2, -1.5, -1.2, -1.0]
    a, b = _pair(fa, fb, ra, rb)
    far = _track(np.full(5, -1.0) + 2j * math.pi * 300.0, 2)
    (on,) = M._onsets([a, far, b], x)
    assert not on.above and on.index == 2 and on.partner == 1
    assert on.gap_before == pytest.approx(M._gap(100.0, 90.0))
    assert on.coalescence
    # the partner must be there at both points of the crossing
    b_missing = _track(np.array(rb) + 2j * math.pi * np.array(fb), 1)
    b_missing.eigenvalues[1] = complex(np.nan, np.nan)
    (on,) = M._onsets([a, far, b_missing], x)
    assert on.partner == 2 and not on.coalescence
    # the real parts (partner falling, unstable rising) measured away from the crossing
    a, b = _pair(fa, fb, ra, [-1.0, -1.2, -1.5, -2.2, -2.8])  # partner rises towards low x
    assert not M._onsets([a, b], x)[0].coalescence


# --------------------------------------------------------------------------- against the survivors of the first mutmut run

def test_analyse_gives_each_mode_its_shape_magnitude_and_phase():
    """analyse's modes carry the shape of their own vector (magnitude and phase), not a stand-in."""
    pt = M.analyse(900.0, 60.0, ASYM)
    for m in pt.modes:
        q = m.vector[:7]
        k = int(np.argmax(np.abs(q)))
        rebuilt = m.magnitude * np.exp(1j * np.radians(m.phase_deg))
        assert np.allclose(rebuilt, q / q[k], atol=1e-9)
    assert any(np.any(np.abs(m.phase_deg) > 1.0) for m in pt.modes)


def test_a_real_eigenvalue_counts_once_in_the_tracks_and_the_unstable_rows():
    """A real (divergence) eigenvalue, Im = 0, is its own conjugate: tracked, and listed when
    unstable; a slowly oscillating one (Im = 0.5 rad/s) too."""
    div = [_mode(complex(r, 0.0), [0, 0, 1, 0, 0, 0, 0]) for r in (-2.0, 3.0)]
    slow = [_mode(complex(-1.0, 0.5), [0, 0, 0, 0, 0, 1, 0]) for _ in range(2)]
    osc = [_mode(complex(-1.0, 2 * math.pi * 50), [1, 0, 0, 0, 0, 0, 0]) for _ in range(2)]
    conj = [_mode(complex(-1.0, -2 * math.pi * 50), [1, 0, 0, 0, 0, 0, 0]) for _ in range(2)]
    pts = [M.ModePoint(float(k), 1.0, [div[k], osc[k], slow[k], conj[k]]) for k in range(2)]
    tr = M.track(pts, [0.0, 1.0], "x")
    assert len(tr.tracks) == 3  # the divergence, the slow one and the 50 Hz pair (once)
    t_div = [t for t in tr.tracks if np.all(t.eigenvalues.imag == 0)]
    assert len(t_div) == 1 and list(t_div[0].real) == [-2.0, 3.0]
    assert any(np.all(t.eigenvalues.imag == 0.5) for t in tr.tracks)
    (on,) = tr.onsets
    assert on.track == t_div[0].number and on.frequency == 0.0
    rows = tr.unstable_rows()
    assert [(k, n) for k, n, _ in rows] == [(1, t_div[0].number)]
    assert rows[0][2] is div[1]


def test_track_values_are_floats_and_the_refusal_is_whole():
    pt = M.analyse(700.0, 50.0, DEFAULT)
    tr = M.track([pt, pt], [1, 2], "force")
    assert tr.values.dtype == np.float64 and list(tr.values) == [1.0, 2.0]
    with pytest.raises(UsageError) as e:
        M.track([pt], [1.0], "force")
    assert str(e.value) == "mode tracking needs a sweep of at least 2 points along one variable"


def test_shape_zero_is_the_largest_relative_magnitude_still_called_round_off():
    """Relative magnitudes below SHAPE_ZERO (1e-12) are round-off; 1e-12 itself is kept."""
    v = np.zeros(14, dtype=complex)
    v[0], v[1] = 1.0, M.SHAPE_ZERO
    mag, _ = M.shape_of(v)
    assert mag[1] == M.SHAPE_ZERO
    v[1] = M.SHAPE_ZERO * (1 - 1e-6)
    assert M.shape_of(v)[0][1] == 0.0


def test_gap_of_low_frequencies_is_relative_too():
    assert M._gap(0.3, 0.5) == pytest.approx(0.5)
    assert M._gap(0.0, 0.4) == pytest.approx(2.0)


def test_an_onset_without_a_partner_keeps_its_track_number_and_is_no_coalescence():
    t = _track([complex(-1, 1), complex(1, 1)], 4)
    (on,) = M._onsets([t], np.array([0.0, 1.0]))
    assert on.track == 4 and on.partner is None and on.coalescence is False


def test_onsets_look_past_a_missing_point_and_not_at_the_last_one():
    nan = complex(np.nan, np.nan)
    x = np.array([0.0, 1.0, 2.0, 3.0])
    # missing first point, crossing later: found
    (o,) = M._onsets([_track([nan, complex(-1, 1), complex(1, 1), complex(1, 1)], 0)], x)
    assert o.index == 2 and o.value == pytest.approx(1.5, abs=1e-6)
    # crossing first, missing last point: found (the pair of points 0 and 1 is complete)
    (o,) = M._onsets([_track([complex(-1, 1), complex(1, 1), complex(1, 1), nan], 0)], x)
    assert o.index == 1 and o.value == pytest.approx(0.5, abs=1e-6)


def test_the_gap_at_the_onset_is_the_smaller_of_the_two_points_around_it():
    x = np.arange(4.0)
    # closest (1 %) at the stable point just before the crossing, 5 % just after it
    fa = [100.0, 100.0, 100.5, 102.5]
    fb = [80.0, 90.0, 99.5, 97.5]
    ra, rb = [-1.0, -0.8, -0.4, 0.5], [-1.0, -1.2, -1.4, -2.0]
    a, b = _pair(fa, fb, ra, rb)
    (on,) = M._onsets([a, b], x)
    assert on.index == 3
    assert on.gap == pytest.approx(M._gap(100.5, 99.5)) and on.gap == pytest.approx(0.01)
    # the point before that (k - 2) is far: not the one compared
    assert M._gap(100.0, 90.0) > 0.1


def test_gap_before_is_taken_where_both_modes_are_there():
    x = np.arange(5.0)
    nan = math.nan
    fa = [nan, 100.0, 98.0, 97.5, 97.5]
    fb = [90.0, 94.0, 96.8, 97.5, 97.5]
    ra, rb = [nan, -0.8, -0.2, 0.6, 1.2], [-1.0, -1.2, -1.5, -2.2, -2.8]
    a, b = _pair(fa, fb, ra, rb)
    (on,) = M._onsets([a, b], x)
    assert on.gap_before == pytest.approx(M._gap(100.0, 94.0)) and on.coalescence


def test_a_falling_sweep_judges_the_split_on_its_unstable_side_only():
    """Unstable below the crossing: on the stable (high) side the two real parts are equal
    (as before a merge), so only the unstable side can show the split."""
    x = np.arange(5.0)
    fa = [97.5, 97.5, 98.0, 99.0, 100.0]
    fb = [97.5, 97.5, 96.8, 94.0, 90.0]
    ra = [1.2, 0.6, -1.0, -1.0, -1.0]
    rb = [-2.8, -2.2, -1.0, -1.0, -1.0]
    a, b = _pair(fa, fb, ra, rb)
    (on,) = M._onsets([a, b], x)
    assert not on.above and on.index == 2 and on.coalescence
    # the partner's real part after the crossing (point k + 1 = 3) plays no part
    rb2 = [-2.8, -2.2, -1.0, -3.0, -3.0]
    a, b = _pair(fa, fb, ra, rb2)
    assert M._onsets([a, b], x)[0].coalescence


def test_the_split_is_measured_between_the_ends_of_the_unstable_side():
    x = np.arange(6.0)
    fa = [100.0, 99.0, 98.0, 97.5, 97.5, 97.5]
    fb = [90.0, 94.0, 96.8, 97.5, 97.5, 97.5]
    ra = [-1.0, -0.8, -0.2, 0.6, 1.2, 1.8]
    rb = [-1.0, -1.2, -1.5, -2.2, -2.8, -3.4]
    # the unstable one dips in the middle of its side but ends higher: a split
    a, b = _pair(fa, fb, [-1.0, -0.8, -0.2, 0.6, 0.5, 1.2], rb)
    assert M._onsets([a, b], x)[0].coalescence
    # the partner rises in the middle but ends lower: a split
    a, b = _pair(fa, fb, ra, [-1.0, -1.2, -1.5, -2.2, -2.0, -2.8])
    assert M._onsets([a, b], x)[0].coalescence
    # the partner flat on the unstable side does not fall: no split
    a, b = _pair(fa, fb, ra, [-1.0, -1.2, -1.5, -2.2, -2.2, -2.2])
    assert not M._onsets([a, b], x)[0].coalescence


def test_a_gap_of_exactly_the_coalescence_gap_is_not_merged():
    x = np.arange(4.0)
    fa = [330.0, 315.0, 303.0, 303.0]
    fb = [240.0, 270.0, 297.0, 297.0]   # |303 - 297| / 300 = 0.02 = COALESCENCE_GAP (exact in floats)
    a, b = _pair(fa, fb, [-1.0, -0.5, 0.5, 1.0], [-1.0, -1.5, -2.0, -2.5])
    (on,) = M._onsets([a, b], x)
    assert on.gap == M.COALESCENCE_GAP and not on.coalescence
    a, b = _pair(fa, [240.0, 270.0, 297.1, 297.1], [-1.0, -0.5, 0.5, 1.0], [-1.0, -1.5, -2.0, -2.5])
    assert M._onsets([a, b], x)[0].coalescence
