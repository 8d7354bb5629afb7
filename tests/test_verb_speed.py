"""The verbs' fast paths give what their direct paths give (issue 25).

* boundary.SlopeFamily (the Jacobian as A0 + n E in the friction slope n, one root n* per
  count level) against critical_force / critical_speed (brentq on each speed's or force's
  own bracket): the same values to brentq's tolerance, the same 0 / inf conventions, for
  the paper's brake and others (delta < 1, delta > 1, other masses); a Jacobian that is not
  of that form, or a query reaching a second sign change, takes the direct path;
* boundary.bisect: brentq's roots to its tolerance;
* figures.decimate keeps every pixel column's extremes and the ends;
* figures.fixed_title draws the title where matplotlib's automatic one is on axes with
  nothing above them (the spectrum figures), and figures.savefig's faster PNG level keeps
  the pixels;
* a time-domain worker keeps one FMURunner for all its chunks, with a fresh run's verdicts;
* the modes verb prints its points (its command module imports its analysis lazily).
"""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

from discbrake7dof import physics
from discbrake7dof.physics import DEFAULT
from harness.analysis import boundary as B
from harness.cli import main

REPO = Path(__file__).resolve().parents[1]


BRAKES = {"paper": DEFAULT, "delta 0.6": dataclasses.replace(DEFAULT, delta=0.6),
          "delta 1.8": dataclasses.replace(DEFAULT, delta=1.8),
          "heavier m2": dataclasses.replace(DEFAULT, m2=1.5 * DEFAULT.m2),
          "stiffer k1": dataclasses.replace(DEFAULT, k1=3.0 * DEFAULT.k1)}
SPEEDS = [0.0, 1e-3, 5.0, 25.0, 100.0, 150.0, 250.0, 300.0, 2000.0, -40.0]
FORCES = [0.0, 10.0, 200.0, 500.0, 1000.0, 1500.0, 5000.0, 3e4]


def same(a: float, b: float, atol: float) -> bool:
    """Equal conventions (0.0, inf) exactly, finite values to atol + 1e-9 relative."""
    if a in (0.0, math.inf) or b in (0.0, math.inf):
        return a == b
    return abs(a - b) <= atol + 1e-9 * abs(a)


@pytest.mark.parametrize("name", sorted(BRAKES))
def test_the_slope_family_gives_the_direct_critical_forces_and_speeds(name):
    p = BRAKES[name]
    fam = B.SlopeFamily.of(p)
    assert fam is not None
    for k in (2, 4, 6):
        for v in SPEEDS:
            assert same(fam.critical_force(v, k), B.critical_force(v, k, p=p), 1e-8), (k, v)
        fast = fam.critical_speeds(FORCES, k)
        for F, vc in zip(FORCES, fast):
            assert same(vc, B.critical_speed(F, k, p=p), 1e-8), (k, F)


def test_the_boundary_curves_are_the_direct_ones():
    fb = B.force_boundary(np.linspace(0.0, 300.0, 31), p=DEFAULT)
    sb = B.speed_boundary(np.linspace(0.0, 2000.0, 21), p=DEFAULT)
    for k in (2, 4, 6):
        for v, fc in zip(fb.values, fb.critical[k]):
            assert same(fc, B.critical_force(v, k, p=DEFAULT), 1e-8)
        for F, vc in zip(sb.values, sb.critical[k]):
            assert same(vc, B.critical_speed(F, k, p=DEFAULT), 1e-8)
    # at least some of each convention and of finite values, so the comparison means something
    allv = np.concatenate([fb.critical[k] for k in (2, 4, 6)] + [sb.critical[k] for k in (2, 4, 6)])
    assert np.any(allv == 0.0) and np.any(np.isfinite(allv) & (allv > 0))


def test_a_jacobian_not_affine_in_the_slope_has_no_family(monkeypatch):
    jac = physics.jacobian

    def bent(F, Omega, p):
        A = jac(F, Omega, p)
        A[7][0] -= 1e-6 * F * F          # a stiffness growing with F**2
        return A

    monkeypatch.setattr(physics, "jacobian", bent)
    p = dataclasses.replace(DEFAULT, k2=1.01 * DEFAULT.k2)   # not in the family cache
    assert B.SlopeFamily.of(p) is None
    fb = B.force_boundary([25.0, 150.0], (2,), p=p)
    assert list(fb.critical[2]) == [B.critical_force(v, 2, p=p) for v in (25.0, 150.0)]


def test_a_search_reaching_a_second_sign_change_takes_the_direct_path():
    fam = B.SlopeFamily.of(DEFAULT)
    pos0, root, limit = fam.roots[6]
    assert math.isfinite(limit)   # level 6 turns stable again at large slopes
    for F in (2e5, 1e6):
        assert same(fam.critical_speed(F, 6), B.critical_speed(F, 6, p=DEFAULT), 1e-8)


def test_bisect_finds_brentqs_roots_at_once():
    c = np.array([0.3, 2.0, 7.5, 9.999])
    roots = B.bisect(lambda x: x * x - c[:len(x)] ** 2, 0.0, 10.0, xtol=1e-12, rtol=1e-14,
                     size=c.size)
    for r, ci in zip(roots, c):
        assert abs(r - brentq(lambda x: x * x - ci ** 2, 0.0, 10.0, xtol=1e-12)) <= 2e-12


def test_the_modes_verb_prints_its_points(tmp_path, capsys):
    rc = main(["modes", "--no-animation", "--forces", "500,1000,1500", "--rpm", "25",
               "--output-dir", str(tmp_path), "--no-progress"])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert "least stable point:" in out and "UNSTABLE" in out
    assert "modes tracked by MAC along the force" in out


def test_decimate_keeps_every_pixel_columns_extremes_and_the_ends():
    from harness.presentation.figures import decimate

    rng = np.random.default_rng(7)
    t = np.linspace(0.0, 3.0, 30001)
    y = np.sin(2 * np.pi * 77.4 * t) * np.exp(t) + rng.normal(0.0, 0.3, t.size)
    y[12345] = 50.0                      # a single-sample spike
    columns = 700
    td, yd = decimate(t, y, columns)
    assert td.size < t.size / 5 and td[0] == t[0] and td[-1] == t[-1]
    assert np.all(np.diff(td) > 0) and 50.0 in yd
    col = lambda x: np.minimum((x / 3.0 * columns).astype(int), columns - 1)  # noqa: E731
    for c in range(columns):
        full, kept = y[col(t) == c], yd[col(td) == c]
        assert kept.min() == full.min() and kept.max() == full.max()
    # kept samples are samples of the line, unchanged
    idx = np.searchsorted(t, td)
    assert np.array_equal(t[idx], td) and np.array_equal(y[idx], yd)
    short = np.arange(100.0)
    assert decimate(short, short, columns)[0] is not None and decimate(short, short, columns)[0].size == 100


def _spectrum_like(title):
    """A figure of the history spectrum's make (a log PSD above, a spectrogram with an inset
    colour bar below, a title on each), its titles drawn by title(ax, text, **kw)."""
    from harness.presentation import figures

    plt = figures.pyplot()
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(4, 4))
    figures.fixed_layout(fig, left=0.9, right=1.1, top=0.68, bottom=0.6, hgap=0.8)
    f = np.linspace(0.0, 500.0, 200)
    top.semilogy(f, 1e-3 + np.exp(-((f - 78.0) / 5.0) ** 2) * 1e4, lw=0.8)
    title(top, "0.5 s final window", fontsize=10)
    im = bottom.imshow(np.outer(np.arange(20.0), np.ones(30)), aspect="auto", origin="lower")
    fig.colorbar(im, cax=bottom.inset_axes([1.015, 0.0, 0.025, 1.0]), label="dB")
    title(bottom, "spectrogram of y1''", fontsize=10)
    return fig


def test_a_fixed_title_is_where_the_automatic_one_is_and_the_png_level_keeps_the_pixels(tmp_path):
    from PIL import Image

    from harness.presentation import figures

    plt = figures.pyplot()
    auto, fixed = _spectrum_like(lambda ax, t, **kw: ax.set_title(t, **kw)), \
        _spectrum_like(figures.fixed_title)
    auto.savefig(tmp_path / "auto.png", dpi=80)            # Pillow's own PNG level
    figures.save(fixed, tmp_path / "fixed.png", dpi=80, layout=False)
    plt.close(auto)
    a, b = (np.asarray(Image.open(tmp_path / n)) for n in ("auto.png", "fixed.png"))
    assert a.shape == b.shape and np.array_equal(a, b)
    # on axes with a scale above them the automatic title moves up: no fixed title there
    fig, ax = plt.subplots(figsize=(4, 3))
    ax.secondary_xaxis("top").set_xlabel("line pressure [MPa]")
    ax.set_title("moves")
    fig.canvas.draw()
    assert ax.title.get_position()[1] > 1.0
    plt.close(fig)


def test_a_worker_keeps_one_runner_for_all_its_chunks_and_its_verdicts_are_a_fresh_ones(
        native_fmu, monkeypatch):
    from harness.analysis import time_domain as TD
    from harness.simulation import fmu as fmu_module

    made = []

    class Counting(fmu_module.FMURunner):
        def __init__(self, path):
            made.append(path)
            super().__init__(path)

    monkeypatch.setattr(fmu_module, "FMURunner", Counting)
    tasks = [TD.TimeDomainTask(str(native_fmu), F, v, 1.0, 1e-3, parameters=DEFAULT)
             for v in (25.0, 250.0) for F in (500.0, 1500.0)]
    fresh = [r for t in tasks for r in TD.run_time_domain_chunk([t])]   # a runner each
    assert len(made) == len(tasks)
    made.clear()
    monkeypatch.setattr(TD, "_in_worker", lambda: True)
    monkeypatch.setattr(TD, "_WORKER_RUNNERS", {})
    kept = TD.run_time_domain_chunk(tasks[:2]) + TD.run_time_domain_chunk(tasks[2:])
    assert len(made) == 1                         # one runner for both chunks
    assert kept == fresh                          # reset between runs: a fresh run's verdicts
    assert len({r.verdict for r in kept}) >= 2      # cells of different kinds
    for r in TD._WORKER_RUNNERS.values():
        r.close()


@pytest.mark.parametrize("n, nperseg", [(5001, 2048), (5001, 1001), (777, 777), (4096, 256)])
def test_the_history_spectrum_is_scipys_welch(n, nperseg):
    from scipy import signal

    from harness.analysis.history import welch

    rng = np.random.default_rng(n)
    t = np.arange(n) * 1e-4
    x = np.sin(2 * np.pi * 77.4 * t) * 300.0 + rng.normal(0.0, 5.0, n) + 40.0
    f, P = welch(x, 1e4, nperseg)
    fr, Pr = signal.welch(x, fs=1e4, nperseg=nperseg)
    assert np.array_equal(f, fr)
    assert np.allclose(P, Pr, rtol=1e-10, atol=1e-12 * Pr.max())


def test_table3_takes_the_paper_grid_it_is_given_and_evaluates_it_otherwise(monkeypatch):
    from harness.paper import PAPER_FORCES, PAPER_SPEEDS

    full = B.evaluate_grid(PAPER_FORCES, PAPER_SPEEDS, p=DEFAULT)
    small = B.evaluate_grid([500.0, 1000.0], [25.0, 150.0], p=DEFAULT)
    direct = B.compare_table3(DEFAULT)
    calls = []
    real = B.evaluate_grid
    monkeypatch.setattr(B, "evaluate_grid", lambda *a, **k: calls.append(a) or real(*a, **k))
    given = B.compare_table3(DEFAULT, full)
    assert calls == [] and given.grid is full
    assert (given.agree, given.total, given.differing) == (direct.agree, direct.total, direct.differing)
    other = B.compare_table3(DEFAULT, small)    # not the paper's grid: the paper's is evaluated
    assert len(calls) == 1 and (other.agree, other.differing) == (direct.agree, direct.differing)


_FIGURES_IN_A_FRESH_PROCESS = r"""
import sys
from pathlib import Path
import numpy as np
from harness.presentation import figures
plt = figures.pyplot_without_docstrings() if sys.argv[2] == "without" else figures.pyplot()
import matplotlib.lines
print("table" if "Properties:" in (matplotlib.lines.Line2D.set.__doc__ or "") else "none")
from discbrake7dof.physics import DEFAULT
from harness.analysis import boundary as B
from harness.presentation import stability_plots as S
t = np.linspace(0.0, 0.3, 3001)
fig, (ax, bx) = plt.subplots(2, 1, figsize=(5, 4))
ax.plot(t, np.sin(2 * np.pi * 78.0 * t) * np.exp(3 * t), lw=0.5, label="y1''")
ax.legend(fontsize=7)
bx.specgram(np.sin(2 * np.pi * 40 * t), NFFT=64, Fs=1e4, noverlap=48)
figures.fixed_title(ax, "a title", fontsize=9)
figures.save(fig, Path(sys.argv[1]) / "lines.png", dpi=60, layout=False)
S.plot_count_map(B.evaluate_grid([500.0, 1000.0], [25.0, 150.0], p=DEFAULT),
                 Path(sys.argv[1]) / "counts.png")
"""


def test_the_renderers_matplotlib_without_docstrings_draws_the_same_bytes(tmp_path):
    """The renderer's import of matplotlib skips the artists' property tables in their
    docstrings (figures.pyplot_without_docstrings): the figures are byte for byte those of a
    process with the docstrings."""
    import subprocess
    import sys

    seen = {}
    for how in ("with", "without"):
        (tmp_path / how).mkdir()
        proc = subprocess.run([sys.executable, "-c", _FIGURES_IN_A_FRESH_PROCESS,
                               str(tmp_path / how), how],
                              capture_output=True, text=True, cwd=REPO, timeout=120)
        assert proc.returncode == 0, proc.stderr
        seen[how] = proc.stdout.split()[0]
    assert seen == {"with": "table", "without": "none"}
    for name in ("lines.png", "counts.png"):
        assert (tmp_path / "with" / name).read_bytes() == (tmp_path / "without" / name).read_bytes()


def test_the_command_line_runs_openblas_on_one_thread_unless_the_user_chose():
    """cli.run sets OPENBLAS_NUM_THREADS=1 before numpy is imported (the workers, report steps
    and figure processes inherit it); a thread count the user set, under any of the names
    OpenBLAS reads, is kept."""
    import subprocess
    import sys

    from harness.cli import BLAS_THREAD_VARIABLES, one_blas_thread

    env = {}
    one_blas_thread(env)
    assert env == {"OPENBLAS_NUM_THREADS": "1"}
    for name in BLAS_THREAD_VARIABLES:
        env = {name: "3"}
        one_blas_thread(env)
        assert env == {name: "3"}
    probe = ("import os, sys; import harness.cli as c; "
             "c.main = lambda: print(os.environ.get('OPENBLAS_NUM_THREADS'), 'numpy' in sys.modules) or 0; "
             "c.run()")
    clean = {k: v for k, v in __import__("os").environ.items() if k not in BLAS_THREAD_VARIABLES}
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         cwd=REPO, env=clean, timeout=60).stdout.split()
    assert out == ["1", "False"]


def test_the_eigenvalues_are_the_same_numbers_on_one_blas_thread_or_more():
    import subprocess
    import sys

    from harness.cli import BLAS_THREAD_VARIABLES

    code = ("import numpy as np; from discbrake7dof.physics import DEFAULT; "
            "from harness.analysis import linear; "
            "print(np.array([linear.eigenvalues(f, v * 2 * np.pi / 60, DEFAULT) "
            "for f in (500.0, 1000.0, 1500.0) for v in (15.0, 150.0, 250.0)]).tobytes().hex())")
    clean = {k: v for k, v in __import__("os").environ.items() if k not in BLAS_THREAD_VARIABLES}
    out = [subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO,
                          env={**clean, "OPENBLAS_NUM_THREADS": n}, timeout=60).stdout
           for n in ("1", "2")]
    assert out[0] and out[0] == out[1]
