"""Issue 23, s.5: each mode's frequency and growth rate tracked along a sweep (MAC with the
Hungarian assignment), the coalescence of two modes marked, every unstable mode tabled.

The paper's brake turns unstable by the Stribeck law's negative damping: the 77 Hz mode's
real part crosses zero at the critical force (793.3 N at 150 rpm) while its frequency stays
put, far from its nearest neighbour, i.e. no coalescence (checked against the eigenvalues:
the frequencies of the paper's brake move by < 0.01 Hz over 400-1600 N). A coalescence is
checked on a two-mass follower-force model (Hoffmann's), whose two modes merge where theory
says; a mode of the other (decoupled) block of eq. 1 is never a partner, however close."""
from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from discbrake7dof.physics import DEFAULT

from harness.analysis import boundary, modes as M
from harness.cli import main

F_FINE = np.linspace(400.0, 1600.0, 241)


@pytest.fixture(scope="module")
def paper_force_sweep():
    return M.track([M.analyse(f, 150.0, DEFAULT) for f in F_FINE], F_FINE, "force")


def test_the_paper_s_mode_turns_unstable_at_the_critical_force_by_negative_damping(
        paper_force_sweep):
    tr = paper_force_sweep
    first = tr.onsets[0]
    assert first.value == pytest.approx(boundary.critical_force(150.0, p=DEFAULT), rel=1e-4)
    assert first.above and first.frequency == pytest.approx(77.38, abs=0.01)
    # its nearest neighbour on its coordinates (y1, y2, yc) is far and stays there: no
    # merging, so no coalescence
    assert first.gap > 0.1 and first.gap == pytest.approx(first.gap_before, rel=1e-2)
    assert not first.coalescence and tr.coalescences == []
    # the other onsets are those of the 4- and 6-eigenvalue boundaries
    assert [o.value for o in tr.onsets[1:]] == pytest.approx(
        [boundary.critical_force(150.0, level=k, p=DEFAULT) for k in (4, 6)], rel=1e-4)


def test_tracking_is_continuous_on_a_fine_sweep(paper_force_sweep):
    """No swaps: every track keeps its shape (MAC ~ 1) and its frequency, although the real
    parts of the 77 Hz and 233 Hz modes cross near 1250 N (the least-stable order swaps)."""
    tr = paper_force_sweep
    assert len(tr.tracks) == 7 and tr.min_mac > 0.9999
    for t in tr.tracks:
        assert np.all(np.isfinite(t.frequency))
        assert np.max(np.abs(np.diff(t.frequency))) < 0.01
    lo = [t for t in tr.tracks if abs(t.frequency[0] - 77.4) < 0.1][0]
    hi = [t for t in tr.tracks if abs(t.frequency[0] - 233.0) < 0.1][0]
    cross = np.diff(np.sign(lo.real - hi.real))
    assert np.count_nonzero(cross) == 1  # the real parts do cross once in this sweep
    # a coarse sweep gives the same tracks at its points
    coarse = F_FINE[::20]
    tc = M.track([M.analyse(f, 150.0, DEFAULT) for f in coarse], coarse, "force")
    for a, b in zip(tr.tracks, tc.tracks):
        assert a.eigenvalues[::20] == pytest.approx(b.eigenvalues, rel=1e-12)


def _hoffmann_point(mu: float, kappa: float = 4.0e4, c: float = 0.4) -> M.ModePoint:
    """Two unit masses on springs k1, k2 with a follower-force (friction) coupling
    K = [[k1, mu kappa], [-mu kappa, k2]] and damping c each, written into ModePoint's
    7-DOF shapes (DOFs y1, y2; the rest zero)."""
    k1, k2 = (2 * math.pi * 70.0) ** 2, (2 * math.pi * 80.0) ** 2
    K = np.array([[k1, mu * kappa], [-mu * kappa, k2]])
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-K, -c * np.eye(2)]])
    lam, V = np.linalg.eig(A)
    modes = []
    for k in np.lexsort((-lam.imag, -lam.real)):
        v = np.zeros(14, dtype=complex)
        v[[0, 1, 7, 8]] = V[:, k] / np.linalg.norm(V[:, k])
        mag, ph = M.shape_of(v)
        modes.append(M.Mode(complex(lam[k]), v, mag, ph))
    return M.ModePoint(mu, 150.0, modes)


def test_a_coalescence_is_marked_where_two_modes_merge():
    """Hoffmann's model: undamped, the frequencies merge at mu kappa = (k2 - k1) / 2; with
    equal damping c the merged pair splits into real parts -c/2 +- s and turns unstable
    just after. The tracker marks it a coalescence; it tracks both modes through the merge."""
    kappa = 4.0e4
    k1, k2 = (2 * math.pi * 70.0) ** 2, (2 * math.pi * 80.0) ** 2
    mu_c = (k2 - k1) / 2.0 / kappa
    mus = np.linspace(0.0, 1.6 * mu_c, 321)
    tr = M.track([_hoffmann_point(m, kappa) for m in mus], mus, "mu")
    assert len(tr.tracks) == 2
    (on,) = tr.onsets
    assert on.coalescence and on.partner is not None and on.above
    assert mu_c < on.value < 1.05 * mu_c
    assert on.gap < M.COALESCENCE_GAP < on.gap_before  # 13 % apart at mu = 0
    a, b = tr.tracks
    before = mus < 0.9 * mu_c
    assert np.all(np.abs(a.frequency[before] - b.frequency[before]) > 0.5)  # distinct
    after = mus > 1.1 * mu_c
    # merged: one frequency; the real parts split about -c/2 (trace: their sum is -c)
    assert np.all(np.abs(a.frequency[after] - b.frequency[after]) < 1e-6 * a.frequency[after])
    assert np.all(np.maximum(a.real, b.real)[after] > 0) and np.all(
        np.minimum(a.real, b.real)[after] < -0.4)
    assert a.real[after] + b.real[after] == pytest.approx(np.full(after.sum(), -0.4), abs=1e-6)
    # the same model without the coupling never turns unstable: no onset at all
    flat = M.track([_hoffmann_point(0.0, kappa) for _ in mus[:5]], mus[:5], "mu")
    assert flat.onsets == []


def test_modes_verb_writes_the_tracking_and_the_unstable_table(tmp_path, capsys):
    out = tmp_path / "m"
    assert main(["modes", "--forces", "400:1600:25", "--rpm", "150", "--no-animation",
                 "--output-dir", str(out)]) == 0
    text = capsys.readouterr().out
    assert "mode 1 (77.38 Hz) is unstable above 793.3" in text
    assert "negative damping, no coalescence" in text
    data = json.loads((out / "mode_tracking.json").read_text())
    assert "NaN" not in (out / "mode_tracking.json").read_text()
    assert data["variable"] == "force" and len(data["tracks"]) == 7
    assert [o["coalescence"] for o in data["onsets"]] == [False, False, False]
    # every unstable mode at every point: n_unstable / 2 rows per point (one per pair)
    modes_json = json.loads((out / "modes.json").read_text())["points"]
    expected = sum(sum(e["unstable"] for e in pt["eigenvalues"]) // 2 for pt in modes_json)
    with open(out / "unstable_modes.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == expected == len(data["unstable"]) > 0
    assert all(float(r["real[1/s]"]) > 0 for r in rows)
    assert {"force[N]", "disc_speed[rpm]", "mode", "frequency[Hz]"} <= set(rows[0])
    assert (out / "mode_tracking.png").stat().st_size > 20_000


def test_a_speed_sweep_through_zero_leaves_the_stuck_point_out_of_the_tracks(tmp_path, capsys):
    out = tmp_path / "s"
    assert main(["modes", "--force", "1000", "--speeds", "0:300:31", "--no-animation",
                 "--output-dir", str(out)]) == 0
    text = capsys.readouterr().out
    assert "is unstable below 209.6" in text  # the critical speed at 1000 N: 209.69 rpm
    data = json.loads((out / "mode_tracking.json").read_text())
    assert data["values"][0] == 0.0
    assert all(t["frequency"][0] is None and t["real"][0] is None for t in data["tracks"])
    assert all(t["frequency"][1] is not None for t in data["tracks"])
    assert all(o["unstable"] == "below" for o in data["onsets"])
    assert data["stuck_points"] == [0] and "linings stick" in data["null_reason"]["frequency, real"]


def test_a_single_point_or_a_grid_is_not_tracked(tmp_path):
    out = tmp_path / "p"
    assert main(["modes", "--no-animation", "--output-dir", str(out)]) == 0
    assert not (out / "mode_tracking.png").exists()
    assert not (out / "unstable_modes.csv").exists()
    assert main(["modes", "--forces", "600,900,1200", "--speeds", "50,150", "--no-animation",
                 "--output-dir", str(out)]) == 0
    assert not (out / "mode_tracking.json").exists()
    # a grid still gets the table of every unstable mode at every point (no track numbers)
    with open(out / "unstable_modes.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    pts = [M.analyse(F, v, DEFAULT) for v in (50.0, 150.0) for F in (600.0, 900.0, 1200.0)]
    assert len(rows) == sum(pt.n_unstable // 2 for pt in pts) > 0
    assert {r["mode"] for r in rows} == {""}


def test_a_coarse_sweep_through_a_coalescence_is_reported_doubtful(capsys):
    """Four points across Hoffmann's coalescence: the shapes change too much between points
    (worst MAC 0.75 < 0.9): the verb says to refine the sweep; a fine sweep does not."""
    from harness.commands.modes import _print_tracking

    kappa = 4.0e4
    mu_c = ((2 * math.pi * 80.0) ** 2 - (2 * math.pi * 70.0) ** 2) / 2.0 / kappa
    coarse = np.linspace(0.0, 1.6 * mu_c, 4)
    tr = M.track([_hoffmann_point(m, kappa) for m in coarse], coarse, "force")
    assert tr.min_mac < M.MAC_DOUBTFUL
    _print_tracking(tr)
    out = capsys.readouterr().out
    assert "doubtful" in out and "refine the sweep" in out and "coalescence with mode" in out
    fine = np.linspace(0.0, 1.6 * mu_c, 161)
    _print_tracking(M.track([_hoffmann_point(m, kappa) for m in fine], fine, "force"))
    assert "doubtful" not in capsys.readouterr().out


#: a symmetric brake heavier than the paper's: its y1/y2 anti-phase lining mode (205 Hz, the
#: tangential block) turns unstable 1.3 % from the x1/x2 normal mode (208 Hz, the normal
#: block, which friction does not reach: its eigenvalue is the same at every force)
HEAVY = dict(m1=0.6, m2=0.6, mc=7.5, k2=1e6, k5=2e6, k6=2.5e6, c2=45.0, A_piston=4.5e-4)
Y_BLOCK, X_BLOCK = slice(0, 3), slice(3, 7)


def test_a_mode_of_the_other_block_is_no_coalescence_partner_however_close():
    """The tangential (y1, y2, yc) and normal (x1, x2, xc, xd) blocks of eq. 1 are decoupled:
    a y mode and an x mode cannot couple. The heavy brake's anti-phase lining mode turns
    unstable at 1.3 % from the 208 Hz x mode, whose real part changes only by round-off:
    negative damping, its partner (if any) a mode of its own block."""
    p = DEFAULT.with_values(**HEAVY).validated()
    forces = np.linspace(225.0, 1350.0, 6)
    tr = M.track([M.analyse(f, 25.0244, p) for f in forces], forces, "force")
    by_number = {t.number: t for t in tr.tracks}
    x_modes = [t for t in tr.tracks
               if np.all(np.abs(t.shapes[:, Y_BLOCK]) < 1e-9 * np.abs(t.shapes).max())]
    assert len(x_modes) == 4  # the 4 normal-block modes: no y motion
    for t in x_modes:  # friction does not reach them: their eigenvalues do not move
        assert np.ptp(t.real) < 1e-9 * np.abs(t.eigenvalues).max()
    x_numbers = {t.number for t in x_modes}
    assert len(tr.onsets) == 2
    for o in tr.onsets:
        assert o.track not in x_numbers  # the unstable modes are tangential
        assert not o.coalescence
        assert o.partner is None or o.partner not in x_numbers
        if o.partner is not None:
            t, q = by_number[o.track], by_number[o.partner]
            assert M.overlap(t.shapes[o.index], q.shapes[o.index]) >= M.SHARED_DOF_MIN
    # the nearest mode in frequency was the x mode 208 Hz, 1.3 % away: it is still there
    anti = by_number[tr.onsets[-1].track]
    nearest = min(x_modes, key=lambda t: abs(t.frequency[-1] - anti.frequency[-1]))
    assert abs(nearest.frequency[-1] - anti.frequency[-1]) < 0.02 * anti.frequency[-1]
    assert M.overlap(anti.shapes[-1], nearest.shapes[-1]) < M.SHARED_DOF_MIN
    assert tr.coalescences == []


def test_modes_verb_on_the_heavy_brake_reports_negative_damping_not_coalescence(tmp_path, capsys):
    args = ["modes", "--pressures", "0.5:3:6", "--speed-kmh", "3", "--no-animation",
            "--output-dir", str(tmp_path / "h")]
    for k, v in HEAVY.items():
        args += ["--set", f"{k}={v:g}"]
    assert main(args) == 0
    text = capsys.readouterr().out
    assert "coalescence with mode" not in text
    assert text.count("negative damping") == 2
    data = json.loads((tmp_path / "h" / "mode_tracking.json").read_text())
    assert [o["coalescence"] for o in data["onsets"]] == [False, False]


def test_a_split_or_an_approach_of_round_off_size_is_none():
    """A partner whose real part moves by round-off (1e-13 of its |lambda|), or whose gap
    closes by round-off, does not make a coalescence; a real split does."""
    x = np.arange(5.0)
    fa = [100.0, 99.0, 98.0, 97.5, 97.5]
    fb = [90.0, 94.0, 96.8, 97.5, 97.5]
    ra = [-1.0, -0.8, -0.2, 0.6, 1.2]

    def pair(rb, fa=fa, fb=fb):
        return (M.Track(0, np.asarray(ra) + 2j * math.pi * np.asarray(fa), np.full(5, np.nan)),
                M.Track(1, np.asarray(rb) + 2j * math.pi * np.asarray(fb), np.full(5, np.nan)))

    flat = -18.6910758429115
    noisy = [flat, flat, flat, flat, flat - 2.8e-13]
    assert not M._onsets(list(pair(noisy)), x)[0].coalescence
    assert M._onsets(list(pair([-1.0, -1.2, -1.5, -2.2, -2.8])), x)[0].coalescence
    # already as close at the stable end but for round-off: no approach
    same_a = [97.5] * 5
    same_b = [97.4 + 1e-12, 97.4, 97.4, 97.4, 97.4]
    o = M._onsets(list(pair([-1.0, -1.2, -1.5, -2.2, -2.8], same_a, same_b)), x)[0]
    assert o.gap < M.COALESCENCE_GAP and not o.coalescence
