"""What a user reads and looks at, round two (issue 23, section 5): the report's validation
section, and the figures' layout (titles inside the figure, labels clear of colour bars,
colour bars where colour carries a value, every line in the legend)."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest


# --------------------------------------------------------------------------- the report

def _two_case_json(tmp_path) -> Path:
    from harness.validation import validate as V

    tol = V.load_tolerances()
    checks = []
    for case, freq_err in (("paper_150rpm_1000N", 1e-6), ("paper_150rpm_500N", 4e-5)):
        for sig in ("a_y1", "a_y2", "a_yc"):
            checks += [V.Check(case, sig, "nrmse", 3e-4, None, 3e-4, 3e-3, True),
                       V.Check(case, sig, "frequency", 77.36, 77.36, freq_err, 2e-5,
                               freq_err <= 2e-5)]
        checks.append(V.Check(case, "a_x1", "rms_final", 1e-12, 5e-12, None, 1e-9, True))
    rep = V.Report("X.fmu", "artifacts/reference", {}, ["paper_150rpm_1000N", "paper_150rpm_500N"],
                   checks, tolerances=tol)
    path = tmp_path / "validation.json"
    V.write_json(rep, path)
    return path


def test_report_validation_section_has_one_row_per_case_and_links_the_full_table(tmp_path):
    from harness.commands.report import validation_lines

    report_dir = tmp_path / "report"
    report_dir.mkdir()
    full = report_dir / "validation_checks.md"
    text = "\n".join(validation_lines(_two_case_json(tmp_path), full))
    rows = [line for line in text.splitlines() if line.startswith("| paper_")]
    assert [r.split("|")[1].strip() for r in rows] == ["paper_150rpm_1000N", "paper_150rpm_500N"]
    ok, bad = rows
    assert "| passed |" in ok and "7 of 7" in ok
    # the check nearest its tolerance: nrmse 3e-4 of 3e-3 (0.1) beats frequency 1e-6 of 2e-5
    assert "`a_y1` nrmse" in ok and "| 0.1 |" in ok
    assert "**FAILED (3)**" in bad and "4 of 7" in bad
    assert "`a_y1` frequency" in bad and "| 2 |" in bad
    assert "**FAILED (3 of 14 checks)**" in text
    # the link resolves, from the report's folder, to the full tables
    links = re.findall(r"\]\(([^)]+\.md)\)", text)
    assert links == ["validation_checks.md"]
    target = report_dir / links[0]
    assert target.is_file()
    held = target.read_text()
    assert held.count("| paper_150rpm_500N | a_") == 4  # every signal of the case
    assert "**FAIL 4e-05 > 2e-05**" in held


def test_report_validation_section_names_a_run_that_failed(tmp_path):
    from harness.commands.report import validation_lines
    from harness.validation import validate as V

    checks = [V.Check("decel_stop_2MPa", "*", "run", None, None, None, 0.0, False, "FMU error")]
    rep = V.Report("X.fmu", "ref", {}, ["decel_stop_2MPa"], checks, tolerances=V.load_tolerances())
    V.write_json(rep, tmp_path / "v.json")
    text = "\n".join(validation_lines(tmp_path / "v.json", tmp_path / "full.md"))
    row = next(x for x in text.splitlines() if x.startswith("| decel_stop_2MPa"))
    assert "**FAILED (1)**" in row and "FMU error" in row and "| – |" in row


def test_report_validation_section_says_when_the_brake_is_not_the_references(tmp_path):
    """validate's note that the build carries another brake than the references' reaches the
    report (the report's excerpt of the step's output cut it off)."""
    from harness.commands.report import validation_lines
    from harness.validation import validate as V

    checks = [V.Check("paper_150rpm_1000N", "y1", "nrmse", 0.5, 3e-3, None, 0.0, False, "")]
    rep = V.Report("X.fmu", "ref", {}, ["paper_150rpm_1000N"], checks, tolerances=V.load_tolerances(),
                   brake_differences={"paper_150rpm_1000N": {"m1": (0.5, 0.35)}})
    V.write_json(rep, tmp_path / "v.json")
    note = V.brake_note(rep)
    assert "m1" in note
    assert f"**{note}**" in validation_lines(tmp_path / "v.json", tmp_path / "full.md")


# --------------------------------------------------------------------------- figure layout

@pytest.fixture
def kept(monkeypatch):
    """The figures that figures.save writes, kept open (drawn) for their layout to be read."""
    from harness.presentation import figures

    plt = figures.pyplot()
    real_save, real_close = figures.save, plt.close
    figs = []

    def save(fig, path, *args, **kwargs):
        figs.append(fig)
        return real_save(fig, path, *args, **kwargs)

    monkeypatch.setattr(figures, "save", save)
    monkeypatch.setattr(plt, "close", lambda *a, **k: None)
    yield figs
    for f in figs:
        real_close(f)


def _extents(fig):
    """Window extents of everything drawn: each axes with its decorations (ticks, labels,
    title, legend, secondary scales) and the figure's own texts."""
    r = fig.canvas.get_renderer()
    boxes = [a.get_tightbbox(r) for a in fig.axes]
    boxes += [t.get_window_extent(r) for t in fig.texts if t.get_text()]
    return [b for b in boxes if b is not None]


def _all_inside(fig, tol: float = 1.5):
    W, H = fig.bbox.width, fig.bbox.height
    for b in _extents(fig):
        assert b.x0 >= -tol and b.y0 >= -tol and b.x1 <= W + tol and b.y1 <= H + tol, \
            (b, W, H)


def _title(fig):
    """The figure's title: its own text at the top, else the first axes' title."""
    texts = [t for t in fig.texts if t.get_text()] or [fig.axes[0].title]
    return max(texts, key=lambda t: t.get_window_extent(fig.canvas.get_renderer()).y1)


def _overlap(a, b) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def _colorbar_of(ax):
    for artist in [*ax.images, *ax.collections]:
        if getattr(artist, "colorbar", None) is not None:
            return artist.colorbar
    return None


def _heatmap_checks(fig):
    """Title inside the figure, a colour bar, and the right-hand km/h label clear of it."""
    _all_inside(fig)
    r = fig.canvas.get_renderer()
    ax = fig.axes[0]
    cb = _colorbar_of(ax)
    assert cb is not None, "no colour bar"
    right = [c for c in ax.child_axes if c.yaxis.get_label().get_text().startswith("vehicle speed")]
    assert right, "no km/h scale"
    label = right[0].yaxis.get_label().get_window_extent(r)
    assert not _overlap(label, cb.ax.get_tightbbox(r)), "the km/h label runs into the colour bar"
    for t in right[0].get_yticklabels():
        if t.get_text():
            assert not _overlap(t.get_window_extent(r), cb.ax.get_tightbbox(r))


@pytest.mark.parametrize("forces,speeds", [
    ([500.0, 1000.0, 1500.0, 2000.0], [15.0, 100.0, 150.0, 250.0]),
    ([1000.0, 1200.0], [2.0, 4.0, 8.0]),        # km/h ticks of five characters (0.479)
    (None, None),                                         # the paper's Table 3 grid
    (list(np.arange(200.0, 3200.0, 200.0)), [10.0, 50.0, 100.0, 150.0, 200.0, 300.0])])
def test_stability_heat_maps_keep_title_labels_and_colour_bar_apart(kept, tmp_path, forces, speeds):
    from discbrake7dof.physics import Parameters
    from harness.analysis import boundary
    from harness.presentation import stability_plots as sp

    grid = boundary.evaluate_grid(forces, speeds, p=Parameters()) if forces else \
        boundary.evaluate_grid(p=Parameters())
    sp.plot_count_map(grid, tmp_path / "unstable_counts.png")
    sp.plot_growth_map(grid, tmp_path / "growth_rate.png")
    for fig in kept:
        _heatmap_checks(fig)
    assert (tmp_path / "unstable_counts.png").is_file()


def test_time_domain_agreement_title_is_inside_the_figure(kept, tmp_path):
    from discbrake7dof.physics import Parameters
    from harness.analysis import boundary
    from harness.analysis.time_domain import TimeDomainCell, TimeDomainComparison, TimeDomainResult
    from harness.presentation import stability_plots as sp

    grid = boundary.evaluate_grid([500.0, 1000.0], [100.0, 150.0], p=Parameters())
    cells = []
    for i, v in enumerate(grid.speeds):
        for j, f in enumerate(grid.forces):
            g = float(grid.growth_rate[i, j])
            verdict = "growing" if g > 0 else "decaying"
            cells.append(TimeDomainCell(v, f, int(grid.n_unstable[i, j]), g, verdict,
                                        TimeDomainResult(f, v, verdict, g, g, 0.0, 1.0), "agree"))
    sp.plot_agreement_map(TimeDomainComparison(grid, cells, 1e-3, 3.0), tmp_path / "td.png")
    fig, = kept
    _heatmap_checks(fig)
    title = _title(fig)
    assert "FMU time domain" in title.get_text()
    ext = title.get_window_extent(fig.canvas.get_renderer())
    assert ext.x0 >= 0 and ext.x1 <= fig.bbox.width and ext.y1 <= fig.bbox.height


def test_boundary_legend_hides_no_grid_cell(kept, tmp_path):
    from discbrake7dof.physics import Parameters
    from harness.analysis import boundary
    from harness.presentation import stability_plots as sp

    p = Parameters()
    forces, speeds = [500.0, 1000.0, 1500.0, 2000.0], [15.0, 100.0, 150.0, 250.0]
    grid = boundary.evaluate_grid(forces, speeds, p=p)
    fb, sb = boundary.boundary_curves(forces, speeds, p)   # as `stability` draws it
    sp.plot_boundary(fb, grid, tmp_path / "boundary.png", sb)
    fig, = kept
    _all_inside(fig)
    r = fig.canvas.get_renderer()
    ax = fig.axes[0]
    legend = ax.get_legend().get_window_extent(r)
    for v in grid.speeds:
        for f in grid.forces:
            x, y = ax.transData.transform((v, f))
            assert not (legend.x0 <= x <= legend.x1 and legend.y0 <= y <= legend.y1), (v, f)


def test_history_spectrogram_has_a_colour_bar_and_keeps_the_panels_aligned(kept, tmp_path):
    from discbrake7dof.physics import Parameters
    from harness.analysis import history as H

    t = np.arange(0.0, 1.0 + 1e-12, 1e-4)
    a = np.sin(2 * np.pi * 78.0 * t) * np.exp(t)
    res = np.zeros(len(t), dtype=[("time", float), ("a_y1", float), ("a_yc", float)])
    res["time"], res["a_y1"], res["a_yc"] = t, a, 0.5 * a
    case = H.operating_point_case(Parameters(), F=1000.0, rpm=150.0, stop_time=1.0)
    H.plot_spectrum(case, res, tmp_path / "spectrum.png")
    fig, = kept
    _all_inside(fig)
    top, bottom = fig.axes[:2]
    cb = _colorbar_of(bottom)
    assert cb is not None and "dB" in cb.ax.get_ylabel()
    assert abs(top.get_position().x1 - bottom.get_position().x1) < 1e-6  # one width


@pytest.fixture(scope="module")
def stop_result(fmu_path):
    from discbrake7dof.physics import Parameters
    from harness.analysis import braking
    from harness.simulation.fmu import FMURunner

    with FMURunner(fmu_path) as runner:
        return braking.run_stop(runner, pressure=2e6, v0_kmh=50.0, duration=3.0,
                                rolling_radius=0.318, output_interval=1e-4, p=Parameters())


def test_stop_figure_has_the_onset_in_its_legend_and_a_spectrogram_colour_bar(kept, tmp_path,
                                                                             stop_result):
    import math

    from harness.presentation import stop_and_drag

    assert math.isfinite(stop_result.onset_time)
    stop_and_drag.write_stop_files(stop_result, tmp_path)
    fig, = kept
    _all_inside(fig)
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert any(x.startswith("onset of growth") and f"{stop_result.onset_time:.3f} s" in x
               for x in labels), labels
    spec = next(a for a in fig.axes if a.get_title() == "spectrogram of a_y1")
    cb = _colorbar_of(spec)
    assert cb is not None and "dB" in cb.ax.get_ylabel()
    # the colour bar sits beside the spectrogram; all four panels keep one width
    x1 = {round(a.get_position().x1, 6) for a in fig.axes if a is not cb.ax}
    assert len(x1) == 1


def test_countermeasure_maps_scale_shows_the_envelope_and_has_tight_margins(kept, tmp_path):
    from harness.cli import main
    from harness.presentation import countermeasure_plots as cp

    code = main(["countermeasure", "--pressures", "2,3", "--speeds", "100,150", "--free", "c6",
                 "--no-fmu", "--no-progress", "--output-dir", str(tmp_path / "cm")])
    assert code in (0, 1)
    fig = next(f for f in kept if len(f.axes) == 3)  # maps.png: two maps and the colour bar
    _all_inside(fig)
    r = fig.canvas.get_renderer()
    union = fig.axes[0].get_tightbbox(r).union([a.get_tightbbox(r) for a in fig.axes])
    # margins: the drawing fills the figure but for a thin border (no wide white margins)
    assert union.width >= 0.93 * fig.bbox.width
    mesh = fig.axes[0].collections[0]
    vmax = mesh.norm.vmax
    full = max(float(np.abs(np.asarray(a.collections[0].get_array())).max()) for a in fig.axes[:2])
    assert vmax < 0.5 * full  # the far corner saturates; the envelope's range has the colours
    assert cp.map_scale([np.array([[-3.0, 90.0]])], [0.4, -1.5]) == 3.0
    assert cp.map_scale([np.array([[-3.0, 90.0]])], [0.1]) == 1.0
    assert cp.map_scale([np.array([[-0.5, 0.2]])], [0.4]) == 0.5


def test_probability_map_keeps_the_km_h_label_clear_of_the_colour_bar(kept, tmp_path):
    from harness.cli import main

    code = main(["uncertainty", "--forces", "500,1000,1500", "--speeds", "50,150", "--samples",
                 "40", "--workers", "1", "--no-progress", "--output-dir", str(tmp_path / "u")])
    assert code == 0
    fig, = kept
    _heatmap_checks(fig)


def test_closed_loop_title_fits_and_names_every_comparison(kept, tmp_path):
    from harness.simulation import closed_loop, cosim

    t = np.linspace(0.0, 1.0, 101)
    res = np.zeros(len(t), dtype=[("time", float)] + [(k, float) for k in closed_loop.COLUMNS])
    res["time"], res["vehicle_speed"], res["a_y1"] = t, 13.9 * (1 - t), np.sin(400 * t)
    agreement = {"container vs master": cosim.compare(res, res),
                 "libcosim vs master": cosim.compare(res, res)}
    loop = closed_loop.ClosedLoop(1e-4, 1.0, {"master": res, "container": res}, agreement)
    closed_loop.write_files(loop, tmp_path)
    fig, = kept
    _all_inside(fig)
    title = fig.axes[0].get_title()
    assert "container vs master" in title and "libcosim vs master" in title


# --------------------------------------------------------------------------- modes figures

def test_the_mode_shape_shows_the_phase_of_an_in_phase_mode(tmp_path, monkeypatch):
    """The paper's unstable mode moves y1, y2 and yc nearly in phase: phase 0 drawn as bars
    left the panel empty; each moving DOF now has a marker with its value."""
    import matplotlib

    from discbrake7dof.physics import DEFAULT
    from harness.analysis import modes as M
    from harness.presentation import figures, modes_plots

    pt = M.analyse(1000.0, 150.0, DEFAULT)
    seen = {}
    real_save = figures.save

    def keep(fig, path, **kw):
        seen["fig"] = fig
        return real_save(fig, path, **kw)

    monkeypatch.setattr(figures, "save", keep)
    modes_plots.plot_mode_shape(pt, tmp_path / "shape.png", DEFAULT)
    phase_ax = seen["fig"].axes[1]
    moving = int((pt.least_stable.magnitude > modes_plots.PHASE_FLOOR).sum())
    markers = [ln for ln in phase_ax.get_lines() if ln.get_marker() == "o"]
    assert moving >= 3 and len(markers) == 1 and len(markers[0].get_xdata()) == moving
    assert max(abs(v) for v in markers[0].get_ydata()) < 5  # in phase, drawn at 0 deg
    assert sum(isinstance(t, matplotlib.text.Annotation) for t in phase_ax.texts) == moving


def test_the_stability_diagram_marks_the_unstable_eigenvalues(tmp_path, monkeypatch):
    from discbrake7dof.physics import DEFAULT
    from harness.analysis import modes as M
    from harness.presentation import figures, modes_plots

    points = M.sweep([500.0, 1000.0, 1500.0], [150.0], DEFAULT)
    seen = {}
    real_save = figures.save
    monkeypatch.setattr(figures, "save",
                        lambda fig, path, **kw: seen.setdefault("fig", fig) and real_save(fig, path, **kw))
    modes_plots.plot_stability_diagram(points, tmp_path / "d.png", DEFAULT)
    labels = [t.get_text() for t in seen["fig"].axes[0].get_legend().get_texts()]
    n = sum(m.unstable and m.imag >= 0 for pt in points for m in pt.modes)
    assert n > 0 and f"unstable eigenvalue ({n})" in labels
