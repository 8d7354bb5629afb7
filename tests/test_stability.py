"""Stability harness: Table 3, the boundary, the time-domain check and the CLI's grid input.

The only stored result is the paper's own Table 3 (harness.analysis.stability_map.PAPER_TABLE3);
everything the model says is computed here, from physics.jacobian, with numpy.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from discbrake7dof import physics
from discbrake7dof.physics import DEFAULT, RPM
from harness import cli
from harness.analysis import stability_map as st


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
    assert len(st.PAPER_TABLE3) == len(st.PAPER_SPEEDS) == 8
    assert all(len(row) == len(st.PAPER_FORCES) == 9 for row in st.PAPER_TABLE3)
    assert st.paper_count(700.0, 42.0) == 4 and st.paper_count(123.0, 42.0) is None


def test_table3_agreement_and_differing_cells():
    counts = model_counts(st.PAPER_FORCES, st.PAPER_SPEEDS)
    paper = np.array(st.PAPER_TABLE3)
    expected = {(v, f) for i, v in enumerate(st.PAPER_SPEEDS) for j, f in enumerate(st.PAPER_FORCES)
                if counts[i, j] != paper[i, j]}
    comp = st.compare_table3()
    assert comp.total == 72
    assert comp.agree == 68  # the model reaches 68 of 72 cells (issue/spec)
    assert int(np.sum(counts == paper)) == comp.agree
    assert {(d.rpm, d.F) for d in comp.differing} == expected
    assert len(expected) == 4
    for d in comp.differing:
        i, j = st.PAPER_SPEEDS.index(d.rpm), st.PAPER_FORCES.index(d.F)
        assert (d.paper, d.model) == (paper[i, j], counts[i, j])
        # the critical force is a root of the level-th real part and on the model's side
        assert d.level == max(d.paper, d.model)
        below = st.ordered_real_part(d.critical_force * (1 - 1e-6), d.rpm, d.level)
        above = st.ordered_real_part(d.critical_force * (1 + 1e-6), d.rpm, d.level)
        assert below < 0 < above
        if d.model > d.paper:
            assert d.critical_force < d.F
        else:
            assert d.critical_force > d.F
        assert math.isclose(d.margin, (d.F - d.critical_force) / d.critical_force)


# --------------------------------------------------------------------------- boundary

@pytest.mark.parametrize("speeds,forces", [
    (st.PAPER_SPEEDS, st.PAPER_FORCES),
    (tuple(np.linspace(5.0, 400.0, 9)), tuple(np.linspace(100.0, 3000.0, 30))),
])
def test_boundary_between_grid_forces(speeds, forces):
    grid = st.evaluate_grid(forces, speeds)
    for i, v in enumerate(speeds):
        for level in (2, 4, 6):
            fc = st.critical_force(v, level)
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
    fb = st.force_boundary(np.linspace(10.0, 300.0, 7))
    for v, fc in zip(fb.values, fb.critical[2]):
        assert math.isclose(st.critical_speed(fc), v, rel_tol=1e-6)
        # just above the critical force: unstable at that speed; just below: stable
        assert st.ordered_real_part(fc * 1.001, v) > 0 > st.ordered_real_part(fc * 0.999, v)
    assert math.isnan(st.critical_speed(100.0))  # stable at every speed
    sb = st.speed_boundary([600.0, 1000.0])
    assert sb.critical[2][0] < sb.critical[2][1]


def test_writers(tmp_path):
    grid = st.evaluate_grid()
    comp = st.compare_table3()
    fb = st.force_boundary(np.linspace(0, 300, 16))
    sb = st.speed_boundary(np.linspace(0, 1500, 16))
    files = [st.write_grid_csv(grid, tmp_path / "g.csv"), st.write_table3_csv(comp, tmp_path / "t.csv"),
             st.write_boundary_csv(fb, tmp_path / "fb.csv"), st.write_boundary_csv(sb, tmp_path / "sb.csv"),
             st.plot_count_map(grid, tmp_path / "c.png"), st.plot_growth_map(grid, tmp_path / "g.png"),
             st.plot_boundary(fb, grid, tmp_path / "b.png", sb)]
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
        c = st.classify(t, np.exp(g * t) * carrier, none)
        assert c["verdict"] == expected
        assert abs(c["td_rate"] - g) < 0.01
    stuck = (np.sin(2 * np.pi * 77.0 * t) > 0.9).astype(int)  # sticking once per cycle
    assert st.classify(t, carrier, stuck)["verdict"] == "limit cycle"
    assert st.eigen_verdict(2 * st.MARGINAL_RATE) == "unstable"
    assert st.eigen_verdict(-2 * st.MARGINAL_RATE) == "stable"
    assert st.eigen_verdict(0.5 * st.MARGINAL_RATE) == "marginal"
    assert math.isclose(math.exp(st.MARGINAL_RATE * 2.5), 2.0)


def test_time_domain_agrees_away_from_boundary(fmu_path):
    forces, speeds = (300.0, 1500.0), (15.0, 150.0, 250.0)
    grid = st.evaluate_grid(forces, speeds)
    # these cells are well away from the boundary: several times the marginal band
    assert np.all(np.abs(grid.growth_rate) > 3 * st.MARGINAL_RATE)
    comp = st.time_domain_sweep(fmu_path, grid=grid, workers=2, progress=False)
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
    (["--forces=300,-5"], "negative"),
    (["--forces", "300,abc"], "not a number"),
    (["--speeds", "nan"], "finite"),
    (["--speeds=-15"], "negative"),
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
    assert forces == list(st.PAPER_FORCES) and speeds == list(st.PAPER_SPEEDS)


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
