"""Figures drawn in renderer processes beside a verb's work (harness/presentation/render.py,
issue 25): the same bytes as drawn in-process, a figure's error surfacing as the verb's
internal error, an interrupt ending every renderer, and DISCBRAKE_RENDERERS checked."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from harness.presentation import render

GRID = ["stability", "--forces", "500,1000", "--speeds", "50,150", "--no-progress"]


def _verb(args, renderers, cwd):
    env = {**os.environ, render.RENDERERS_ENV: str(renderers)}
    return subprocess.run([sys.executable, "-m", "harness", *args], env=env, cwd=cwd,
                          capture_output=True, text=True, timeout=300)


def test_a_verbs_figures_are_the_same_bytes_from_the_renderers(tmp_path):
    runs = {}
    for n in (2, 0):
        proc = _verb([*GRID, "--output-dir", str(tmp_path / f"r{n}")], n, tmp_path)
        assert proc.returncode == 0, proc.stderr
        runs[n] = proc
    pngs = sorted(p.name for p in (tmp_path / "r0").glob("*.png"))
    assert pngs == ["boundary.png", "growth_rate.png", "unstable_counts.png"]
    for name in sorted(p.name for p in (tmp_path / "r0").iterdir()):
        if name.startswith("."):
            continue
        assert (tmp_path / "r2" / name).read_bytes() == (tmp_path / "r0" / name).read_bytes(), name
    # "wrote" comes once every figure is drawn, with the same lines
    assert runs[2].stdout.replace(str(tmp_path / 'r2'), 'R') == \
        runs[0].stdout.replace(str(tmp_path / 'r0'), 'R')


def _fails(path):
    raise ValueError("no figure today")


def _writes(path):
    Path(path).write_bytes(b"png")
    return Path(path)


def test_a_figure_that_fails_raises_at_the_pools_end(tmp_path):
    with pytest.raises(ValueError, match="no figure today"):
        with render.pool(1):
            assert render.draw(_writes, tmp_path / "a.png") == tmp_path / "a.png"
            render.draw(_fails, tmp_path / "b.png")
    assert (tmp_path / "a.png").read_bytes() == b"png"
    assert render._current == []


def test_outside_a_pool_draw_draws_at_once(tmp_path):
    assert render.draw(_writes, path=tmp_path / "c.png") == tmp_path / "c.png"
    assert (tmp_path / "c.png").is_file()
    with pytest.raises(TypeError, match="path"):
        render.draw(_writes, 42)


def test_an_interrupt_ends_every_renderer(tmp_path):
    procs = []
    with pytest.raises(KeyboardInterrupt):
        with render.pool(2):
            ex = render._current[-1][0]
            render.wait()
            procs = list(ex._processes.values())
            assert len(procs) == 2 and all(p.is_alive() for p in procs)
            raise KeyboardInterrupt
    assert procs and not any(p.is_alive() for p in procs)
    assert render._current == []


@pytest.mark.parametrize("value", ["two", "-1"])
def test_a_bad_renderer_count_is_refused_with_the_reason(tmp_path, value):
    proc = _verb([*GRID, "--output-dir", str(tmp_path / "x")], value, tmp_path)
    assert proc.returncode == 2
    assert "DISCBRAKE_RENDERERS" in proc.stderr
    assert not (tmp_path / "x").exists()
