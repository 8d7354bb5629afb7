"""Stability harness: Table 3, the boundary, the time-domain check and the CLI's grid input.

The only stored results are the paper's own (harness.paper: Table 3, the dynamometer
findings); everything the model says is computed here, from physics.jacobian, with numpy.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from discbrake7dof import physics
from discbrake7dof.physics import DEFAULT, RPM
from harness import cli, paper, units
from harness.analysis import boundary as st
from harness.analysis import time_domain, verdict
from harness.presentation import stability_plots as plots, tables


def model_counts(forces, speeds, p=DEFAULT):
    """Unstable eigenvalue counts straight from the physics core's Jacobian (numpy)."""
    out = np.zeros((len(speeds), len(forces)), dtype=int)
    for i, v in enumerate(speeds):
        for j, f in enumerate(forces):
            lam = np.linalg.eigvals(np.array(physics.jacobian(f, v * RPM, p)))
            out[i, j] = int(np.sum(lam.real > 1e-9))
    return out


# --------------------------------------------------------------------------- Table 3

def test_paper_table_shape():
    assert len(paper.PAPER_TABLE3) == len(paper.PAPER_SPEEDS) == 8
    assert all(len(row) == len(paper.PAPER_FORCES) == 9 for row in paper.PAPER_TABLE3)
    assert paper.paper_count(700.0, 42.0) == 4 and paper.paper_count(123.0, 42.0) is None
    # the midpoints between the last stable and the first unstable column of each row
    assert paper.table3_boundary()[0] == (15.0, 450.0)
    assert paper.table3_boundary()[-1] == (250.0, 1100.0)


def test_dynamometer_findings_with_the_default_piston_area():
    """The paper's three drags (squeal at 3 km/h and 1.5 MPa only) from the linearization."""
    assert [d.squeal for d in paper.DYNAMOMETER_DRAGS] == [True, False, False]
    for d in paper.DYNAMOMETER_DRAGS:
        rpm = units.rpm_from_kmh(d.speed_kmh)
        F = units.force_from_pressure(d.pressure, DEFAULT)
        assert (linear_count(F, rpm) > 0) == d.squeal, d
        # and not by a hair: the critical force is >= 8 % away from the drag's clamp force
        assert abs(F - st.critical_force(rpm, p=DEFAULT)) > 0.08 * F, d
    # the 2 MPa stop from 50 km/h: unstable only in its final, low-speed stage
    stop = paper.DYNAMOMETER_STOP
    F = units.force_from_pressure(stop.pressure, DEFAULT)
    v0 = units.rpm_from_kmh(stop.speed_kmh)
    assert 0 < st.critical_speed(F, p=DEFAULT) < 0.35 * v0


def linear_count(F, rpm, p=DEFAULT):
    return int(model_counts([F], [rpm], p)[0, 0])


def test_table3_agreement_and_differing_cells():
    counts = model_counts(paper.PAPER_FORCES, paper.PAPER_SPEEDS)
    table = np.array(paper.PAPER_TABLE3)
    expected = {(v, f) for i, v in enumerate(paper.PAPER_SPEEDS)
                for j, f in enumerate(paper.PAPER_FORCES) if counts[i, j] != table[i, j]}
    comp = st.compare_table3(DEFAULT)
    assert comp.total == 72
    assert comp.agree == 68  # the model reaches 68 of 72 cells (issue/spec)
    assert int(np.sum(counts == table)) == comp.agree
    assert {(d.rpm, d.F) for d in comp.differing} == expected
    assert len(expected) == 4
    for d in comp.differing:
        i, j = paper.PAPER_SPEEDS.index(d.rpm), paper.PAPER_FORCES.index(d.F)
        assert (d.paper, d.model) == (table[i, j], counts[i, j])
        # the critical force is a root of the level-th real part and on the model's side
        assert d.level == max(d.paper, d.model)
        below = st.ordered_real_part(d.critical_force * (1 - 1e-6), d.rpm, d.level, p=DEFAULT)
        above = st.ordered_real_part(d.critical_force * (1 + 1e-6), d.rpm, d.level, p=DEFAULT)
        assert below < 0 < above
        if d.model > d.paper:
            assert d.critical_force < d.F
        else:
            assert d.critical_force > d.F
        assert math.isclose(d.margin, (d.F - d.critical_force) / d.critical_force)
    # the four differing cells and the model's boundary there (README, issue 10)
    assert {(d.rpm, d.F): round(d.critical_force, 1) for d in comp.differing} == {
        (42.0, 700.0): 776.7, (42.0, 1000.0): 1025.1, (100.0, 700.0): 653.4, (150.0, 800.0): 793.3}


def test_table3_is_compared_for_the_paper_s_brake_only():
    """Table 3 is the paper's brake: another brake (here Delta mu + 3 % and an outer lining
    heavier than the inner one) is not judged against it (issue 23: 35 of 72 'agreeing' cells
    were reported for another brake); its own grid carries no paper counts."""
    from harness.errors import UsageError

    p = DEFAULT.with_values(delta_mu=1.03 * DEFAULT.delta_mu, m2=0.42)
    with pytest.raises(UsageError, match="Table 3 is the paper's brake"):
        st.compare_table3(p)
    grid = st.evaluate_grid(paper.PAPER_FORCES, paper.PAPER_SPEEDS, p=p)
    assert grid.touches_table3 and not grid.has_paper_cells
    assert (grid.paper() == -1).all()
    assert (grid.n_unstable == model_counts(paper.PAPER_FORCES, paper.PAPER_SPEEDS, p)).all()
    assert st.evaluate_grid(paper.PAPER_FORCES, paper.PAPER_SPEEDS, p=DEFAULT).has_paper_cells


# --------------------------------------------------------------------------- boundary

@pytest.mark.parametrize("speeds,forces", [
    (st.PAPER_SPEEDS, st.PAPER_FORCES),
    (tuple(np.linspace(5.0, 400.0, 9)), tuple(np.linspace(100.0, 3000.0, 30))),
])
def test_boundary_between_grid_forces(speeds, forces):
    grid = st.evaluate_grid(forces, speeds, p=DEFAULT)
    for i, v in enumerate(speeds):
        for level in (2, 4, 6):
            fc = st.critical_force(v, level, p=DEFAULT)
            n = grid.n_unstable[i]
            below = [f for f, c in zip(forces, n) if c < level]
            above = [f for f, c in zip(forces, n) if c >= level]
            assert np.all(np.diff(n) >= 0), "counts must not fall as the force rises"
            if below:
                assert max(below) < fc
            if above:
                assert fc < min(above)
            if below and above:
                assert math.isfinite(fc)


def test_force_and_speed_boundaries_are_inverse():
    fb = st.force_boundary(np.linspace(10.0, 300.0, 7), p=DEFAULT)
    for v, fc in zip(fb.values, fb.critical[2]):
        assert math.isclose(st.critical_speed(fc, p=DEFAULT), v, rel_tol=1e-6)
        # just above the critical force: unstable at that speed; just below: stable
        assert st.ordered_real_part(fc * 1.001, v, p=DEFAULT) > 0 > st.ordered_real_part(fc * 0.999, v, p=DEFAULT)
    sb = st.speed_boundary([600.0, 1000.0], p=DEFAULT)
    assert sb.critical[2][0] < sb.critical[2][1]


def test_ends_of_the_boundary_convention():
    """critical_force: 0.0 if unstable at F = 0, inf if stable up to F_max; critical_speed:
    0.0 if stable at every speed, inf if unstable up to rpm_max (harness.analysis.boundary)."""
    assert st.critical_speed(100.0, p=DEFAULT) == 0.0                       # stable at every speed
    assert st.critical_speed(1e5, rpm_max=500.0, p=DEFAULT) == math.inf     # unstable over the whole range
    assert st.critical_force(150.0, F_max=700.0, p=DEFAULT) == math.inf     # F_crit is 793 N
    assert st.critical_force(150.0, F_max=800.0, p=DEFAULT) == pytest.approx(793.3, abs=0.05)
    assert st.critical_force(1e4, p=DEFAULT) == math.inf                    # beyond 1e7 N
    negative = DEFAULT.with_values(c2=-1.0)                      # unstable without friction
    assert linear_count(0.0, 150.0, negative) > 0
    assert st.critical_force(150.0, p=negative) == 0.0
    # the CSVs and the boundary curve carry the same values
    curve = st.force_boundary([150.0, 1e4], p=DEFAULT)
    assert curve.critical[2][0] == pytest.approx(793.3085, abs=1e-3)
    assert curve.critical[2][1] == math.inf


def test_writers(tmp_path):
    grid = st.evaluate_grid(p=DEFAULT)
    comp = st.compare_table3(DEFAULT)
    fb = st.force_boundary(np.linspace(0, 300, 16), p=DEFAULT)
    sb = st.speed_boundary(np.linspace(0, 1500, 16), p=DEFAULT)
    files = [tables.write_grid_csv(grid, tmp_path / "g.csv"),
             tables.write_table3_csv(comp, tmp_path / "t.csv"),
             tables.write_boundary_csv(fb, tmp_path / "fb.csv"),
             tables.write_boundary_csv(sb, tmp_path / "sb.csv"),
             plots.plot_count_map(grid, tmp_path / "c.png"),
             plots.plot_growth_map(grid, tmp_path / "g.png"),
             plots.plot_boundary(fb, grid, tmp_path / "b.png", sb)]
    for f in files:
        assert f.is_file() and f.stat().st_size > 0
    rows = (tmp_path / "g.csv").read_text().splitlines()
    assert len(rows) == 1 + 72
    assert len((tmp_path / "t.csv").read_text().splitlines()) == 1 + len(comp.differing)


# --------------------------------------------------------------------------- time domain

def test_classifier_on_synthetic_envelopes():
    t = np.arange(0.0, 3.0, 1e-4)
    carrier = np.sin(2 * np.pi * 77.0 * t)
    none = np.zeros_like(t)
    for g, expected in ((-1.5, "decaying"), (1.5, "growing"), (0.02, "marginal"), (-0.02, "marginal")):
        c = verdict.time_domain_verdict(t, np.exp(g * t) * carrier, none)
        assert c.verdict == expected
        assert abs(c.rate - g) < 0.01
        # the uncertainty confirmation's sign test (rate threshold 0) decides every one
        s = verdict.time_domain_verdict(t, np.exp(g * t) * carrier, none, rate_threshold=0.0)
        assert s.verdict == ("growing" if g > 0 else "decaying") and s.rate == c.rate
    stuck = (np.sin(2 * np.pi * 77.0 * t) > 0.9).astype(int)  # sticking once per cycle
    assert verdict.time_domain_verdict(t, carrier, stuck).verdict == "limit cycle"
    # a lining that sticks while the envelope still decays clearly is no limit cycle
    assert verdict.time_domain_verdict(t, np.exp(-1.5 * t) * carrier, stuck).verdict == "decaying"
    assert verdict.eigen_verdict(2 * verdict.MARGINAL_RATE) == "unstable"
    assert verdict.eigen_verdict(-2 * verdict.MARGINAL_RATE) == "stable"
    assert verdict.eigen_verdict(0.5 * verdict.MARGINAL_RATE) == "marginal"
    assert math.isclose(math.exp(verdict.MARGINAL_RATE * 2.5), 2.0)
    # a run too short for the fit (stop time <= FIT_START) decides nothing
    short = t <= 0.5
    v = verdict.time_domain_verdict(t[short], np.exp(1.5 * t[short]) * carrier[short], none[short])
    assert v.verdict == "marginal" and math.isnan(v.rate)
    assert verdict.agreement("marginal", "failed") == "disagree"
    assert verdict.agreement("unstable", "limit cycle") == "agree"
    assert verdict.agreement("stable", "marginal") == "disagree"


def test_time_domain_agrees_away_from_boundary(fmu_path):
    forces, speeds = (300.0, 1500.0), (15.0, 150.0, 250.0)
    grid = st.evaluate_grid(forces, speeds, p=DEFAULT)
    # these cells are well away from the boundary: several times the marginal band
    assert np.all(np.abs(grid.growth_rate) > 3 * verdict.MARGINAL_RATE)
    comp = time_domain.time_domain_sweep(fmu_path, grid=grid, workers=2, progress=False, p=DEFAULT)
    assert len(comp.cells) == 6
    for c in comp.cells:
        assert c.td.error == ""
        assert c.status == "agree", (c.rpm, c.F, c.growth_rate, c.td)
        if c.eigen == "stable":
            assert c.td.verdict == "decaying"
            # in the linear regime the envelope decays at the eigenvalue growth rate
            assert abs(c.td.td_rate - c.growth_rate) < 0.05 * abs(c.growth_rate)
        else:
            assert c.td.verdict in ("growing", "limit cycle")
    assert comp.count("agree") == 6 and not comp.disagreements


# --------------------------------------------------------------------------- CLI input

@pytest.mark.parametrize("argv,words", [
    (["--forces", ""], "empty"),
    (["--forces", ",,"], "empty"),
    (["--forces=300,-5"], "below 0 N"),
    (["--forces", "300,abc"], "not a number"),
    (["--speeds", "nan"], "finite"),
    (["--speeds", "15:x:3"], "not a number"),
    (["--pressures", "1.0,x"], "not a number"),
    (["--speeds-kmh", ""], "empty"),
    (["--speeds-kmh", "3", "--rolling-radius", "0"], "rolling-radius"),
])
def test_bad_grid_arguments(argv, words, capsys, tmp_path):
    rc = cli.main(["stability", *argv, "--output-dir", str(tmp_path)])
    err = capsys.readouterr().err
    assert rc == 2
    assert "discbrake stability: error:" in err and words in err
    assert not any(tmp_path.iterdir())  # nothing written for bad input


def test_unit_conversions():
    parser = cli.build_parser()
    from harness.commands.stability import grid_from_args
    forces, speeds, _ = grid_from_args(parser.parse_args(
        ["stability", "--pressures", "1.0,1.5", "--speeds-kmh", "3,10"]))
    assert forces == pytest.approx([1.0e6 * DEFAULT.A_piston, 1.5e6 * DEFAULT.A_piston])
    assert speeds == pytest.approx([3 / 3.6 / 0.318 / RPM, 10 / 3.6 / 0.318 / RPM])
    assert speeds[0] == pytest.approx(25.0, abs=0.1)  # the paper's 25 rpm = 3 km/h
    forces, speeds, _ = grid_from_args(parser.parse_args(["stability"]))
    assert forces == list(paper.PAPER_FORCES) and speeds == list(paper.PAPER_SPEEDS)


def test_cli_small_grid(tmp_path, capsys):
    rc = cli.main(["stability", "--forces", "300,1000", "--speeds", "15,150",
                   "--output-dir", str(tmp_path)])
    out = capsys.readouterr().out
    assert rc == 0
    assert "68 of 72" in out
    for name in ("grid.csv", "unstable_counts.png", "growth_rate.png", "boundary.png",
                 "boundary_force_vs_speed.csv", "boundary_speed_vs_force.csv"):
        assert (tmp_path / name).is_file()
    assert len((tmp_path / "grid.csv").read_text().splitlines()) == 1 + 4


def test_cli_off_paper_grid_says_nothing_of_table3(tmp_path, capsys):
    rc = cli.main(["stability", "--forces", "650", "--speeds", "120", "--output-dir", str(tmp_path)])
    out = capsys.readouterr().out
    assert rc == 0
    assert "Table 3" not in out and not (tmp_path / "table3_differences.csv").exists()
    grid = st.evaluate_grid([650.0], [120.0], p=DEFAULT)
    assert not grid.has_paper_cells and "Table 3" not in plots.count_map_title(grid)
    assert "Table 3" in plots.count_map_title(st.evaluate_grid([650.0, 700.0], [100.0], p=DEFAULT))


def test_cli_time_domain_small_grid(tmp_path, capsys, fmu_path):
    rc = cli.main(["stability", "--forces", "300", "--speeds", "15,250", "--time-domain",
                   "--fmu", str(fmu_path), "--workers", "1", "--no-progress",
                   "--output-dir", str(tmp_path)])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert "2 of 2 decided cells agree" in out
    rows = (tmp_path / "time_domain.csv").read_text().splitlines()
    assert len(rows) == 3 and all(",decaying," in r and r.endswith(",agree,") for r in rows[1:])
    assert (tmp_path / "time_domain_agreement.png").is_file()


# --------------------------------------------------------------------------- delta > 1: a band

#: a brake whose Stribeck exponent delta = 1.6 > 1: the friction slope vanishes at zero slip
#: and peaks at 0.57 omega_s, so at 800 N it is stable at vanishing speed but unstable from
#: about 20 to 126 rpm (drag, stop and sensitivity say so in words)
BAND_SET = dict(mu_c=0.38, delta_mu=0.1, omega_s=12.0, delta=1.6, k4=1.6e6, md=9.0, c6=80.0)
BAND = DEFAULT.with_values(**BAND_SET).validated()


def _band_args(out, *extra):
    args = ["stability", "--forces", "800", "--speeds", "0,25", "--output-dir", str(out)]
    for k, v in BAND_SET.items():
        args += ["--set", f"{k}={v:g}"]
    return args + list(extra)


def _unstable_speeds(F, level, p, speeds=np.linspace(0.5, 400.0, 160)):
    return [v for v in speeds if st.ordered_real_part(F, float(v), level, p=p) > 0.0]


def test_a_band_of_unstable_speeds_is_not_written_as_stable_at_every_speed(tmp_path, capsys):
    """boundary_speed_vs_force.csv's 0 means "stable at every speed": for the delta > 1 brake
    every force at which some speed is unstable (by the eigenvalues) has no such 0, but an
    empty critical speed and the band's edges, which are roots of the level's real part and
    hold every unstable speed of a scan between them."""
    import csv

    assert cli.main(_band_args(tmp_path)) == 0
    capsys.readouterr()
    with open(tmp_path / "boundary_speed_vs_force.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    found = [(r, k, _unstable_speeds(float(r["F_N"]), k, BAND)) for r in rows[::10]
             for k in (2, 4, 6)]
    banded = [(r, k, bad) for r, k, bad in found if bad]
    assert len(banded) > 10
    for r, k, bad in banded:  # "0" is "stable at every speed": not where a speed is unstable
        assert r[f"critical_speed_rpm_n{k}"] != "0", (k, r)
    for r, k, bad in found:
        F = float(r["F_N"])
        lo, hi = r[f"unstable_from_rpm_n{k}"], r[f"unstable_to_rpm_n{k}"]
        if not bad:  # stable at every scanned speed: no band, or one between two scanned speeds
            if r[f"critical_speed_rpm_n{k}"] == "0":
                assert lo == hi == "", (F, k, r)
            else:
                assert float(hi) - float(lo) < 2.6, (F, k, r)  # the scan's step: 2.5 rpm
        else:
            assert st.ordered_real_part(F, 0.0, k, p=BAND) <= 0.0  # stable at vanishing speed
            assert r[f"critical_speed_rpm_n{k}"] == ""           # so no single critical speed
            lo, hi = float(lo), float(hi)
            assert lo <= min(bad) and max(bad) <= hi
            for edge in (lo, hi):
                assert st.ordered_real_part(F, edge * (1 - 1e-6), k, p=BAND) * \
                    st.ordered_real_part(F, edge * (1 + 1e-6), k, p=BAND) < 0.0


def test_the_band_at_800_n_holds_the_unstable_cells_and_the_console_says_so(tmp_path, capsys):
    """At 800 N the brake is unstable at 25 and 100 rpm (the grid and the eigenvalues) but
    not at vanishing speed: the console says the band, not a critical speed, and gives for
    each level the edges unstable_band finds; grid.csv's critical forces are the console's
    (inf at 0 rpm, where the slope vanishes: "none up to 1e+07 N")."""
    import csv

    assert cli.main(_band_args(tmp_path)) == 0
    out = capsys.readouterr().out
    for v in (25.0, 100.0):
        assert st.ordered_real_part(800.0, v, 2, p=BAND) > 0.0
    assert st.critical_speed(800.0, p=BAND) == 0.0          # "not at vanishing speed"
    line = next(s for s in out.splitlines() if "critical speed at" in s)
    assert "no critical speed below which it is unstable" in line
    for k in (2, 4, 6):
        lo, hi = st.unstable_band(800.0, k, p=BAND)
        assert lo < 25.0 < 100.0 < hi if k == 2 else lo < hi
        assert f"n>={k}: unstable from {lo:.1f} to {hi:.1f} rpm" in line
        # the friction-slope family's band is the direct path's
        flo, fhi = st.SlopeFamily.of(BAND).unstable_bands([800.0], k)
        assert flo[0] == pytest.approx(lo, abs=1e-7) and fhi[0] == pytest.approx(hi, abs=1e-7)
    with open(tmp_path / "grid.csv", newline="") as fh:
        grid = {float(r["rpm"]): float(r["critical_force_N"]) for r in csv.DictReader(fh)}
    assert grid[0.0] == math.inf and "critical force at    0.00 rpm: n>=2: none up to 1e+07 N" in out
    assert f"critical force at   25.00 rpm: n>=2: {grid[25.0]:8.1f} N" in out
    assert grid[25.0] == pytest.approx(st.critical_force(25.0, p=BAND), rel=1e-9) and grid[25.0] < 800.0


def test_delta_at_most_1_has_no_band_and_its_speed_boundary_is_unchanged(tmp_path):
    """The slope is largest at zero slip for delta <= 1: a critical speed says it all (no
    band columns); with delta > 1 the peak is at omega_s ((delta - 1)/delta)^(1/delta)."""
    for p in (DEFAULT, DEFAULT.with_values(delta=0.7).validated()):
        assert st.slope_peak_rpm(p) == 0.0
        sb = st.speed_boundary([600.0, 1000.0], p=p)
        assert sb.bands is None
        header = tables.write_boundary_csv(sb, tmp_path / "sb.csv").read_text().splitlines()[0]
        assert header == "F_N,critical_speed_rpm_n2,critical_speed_rpm_n4,critical_speed_rpm_n6"
    peak = st.slope_peak_rpm(BAND) * RPM  # rad/s
    slopes = [physics.negative_damping(1.0, peak * x, BAND) for x in (0.99, 1.0, 1.01)]
    assert slopes[1] > max(slopes[0], slopes[2])
