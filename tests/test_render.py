"""Figures drawn in the renderer process forked when a verb starts (harness/presentation/
render.py, issue 25), for the eigenvalue verbs: the same bytes and lines as drawn in the
verb's own process, a figure's error surfacing at wait() with its reason (the verb: exit 3),
a figure function without a path refused, and close() ending the renderer and its figure
processes. history, drag and stop: tests/test_history_renderer.py."""
from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from sessions import alive

from harness.presentation import render

GRID = ["stability", "--forces", "500,1000", "--speeds", "50,150", "--no-progress"]


def _verb(args, cwd, serial):
    env = {**os.environ, "DISCBRAKE_SERIAL_FIGURES": "1" if serial else "0"}
    return subprocess.run([sys.executable, "-m", "harness", *args], env=env, cwd=cwd,
                          capture_output=True, text=True, timeout=300)


@pytest.mark.skipif(not hasattr(os, "fork"), reason="the renderer forks")
@pytest.mark.parametrize("verb,names", [
    (GRID, ["boundary.png", "growth_rate.png", "unstable_counts.png"]),
    (["modes", "--force", "1000", "--rpm", "150", "--no-animation"],
     ["mode_shape.png", "stability_diagram.png"]),
    (["sensitivity", "--force", "1000", "--rpm", "150"], ["tornado.png"])])
def test_a_verbs_figures_are_the_same_bytes_from_the_renderer(tmp_path, verb, names):
    runs = {}
    for serial in (False, True):
        out = tmp_path / ("serial" if serial else "forked")
        proc = _verb([*verb, "--output-dir", str(out)], tmp_path, serial)
        assert proc.returncode == 0, proc.stderr
        runs[serial] = proc.stdout.replace(str(out), "OUT")
    a, b = tmp_path / "forked", tmp_path / "serial"
    assert sorted(p.name for p in b.glob("*.png")) == names
    listed = sorted(p.name for p in b.iterdir() if not p.name.startswith("."))
    assert listed == sorted(p.name for p in a.iterdir() if not p.name.startswith("."))
    for name in listed:
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    assert runs[False] == runs[True]   # "wrote ..." once every figure is drawn, the same lines


def _fails(path):
    raise ValueError("no figure today")


def _writes(path):
    Path(path).write_bytes(b"png")
    return Path(path)


def _writes_pid_and_sleeps(path):
    Path(path).write_text(str(os.getpid()))
    time.sleep(60)


@pytest.mark.parametrize("forked", [True, False] if hasattr(os, "fork") else [False])
def test_a_figure_that_fails_is_a_figure_error_with_its_reason(tmp_path, forked):
    with render.Renderer(forked=forked) as r:
        assert r.draw(_writes, tmp_path / "a.png") == tmp_path / "a.png"
        if forked:
            r.draw(_fails, tmp_path / "b.png")
            with pytest.raises(render.FigureError, match="b.png: ValueError: no figure today"):
                r.wait()
        else:   # drawn at once, here: the figure's own exception
            with pytest.raises(ValueError, match="no figure today"):
                r.draw(_fails, tmp_path / "b.png")
    assert (tmp_path / "a.png").read_bytes() == b"png"
    assert not (tmp_path / "b.png").exists()


def test_a_figure_without_a_path_is_refused_before_it_is_drawn(tmp_path):
    with render.Renderer(forked=False) as r:
        assert r.draw(_writes, path=tmp_path / "c.png") == tmp_path / "c.png"
        with pytest.raises(TypeError, match="path"):
            r.draw(_writes, 42)
    assert (tmp_path / "c.png").is_file()




@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_close_ends_the_renderer_and_its_figure_processes(tmp_path):
    mark = tmp_path / "slow.png"
    r = render.Renderer()
    r.draw(_writes_pid_and_sleeps, mark)
    deadline = time.monotonic() + 30
    while not (mark.exists() and mark.read_text()) and time.monotonic() < deadline:
        time.sleep(0.02)
    figure_pid, renderer_pid = int(mark.read_text()), r.pid
    assert alive(figure_pid) and alive(renderer_pid)
    r.close()   # what Ctrl-C, SIGTERM or an error do through `with`
    deadline = time.monotonic() + 5
    while (alive(figure_pid) or alive(renderer_pid)) and time.monotonic() < deadline:
        time.sleep(0.02)
    assert not alive(figure_pid) and not alive(renderer_pid)
    with pytest.raises(render.FigureError, match="closed"):
        r.draw(_writes, tmp_path / "late.png")


_RACE = r"""
import os, signal, sys, time
from harness.presentation.render import Renderer
MAIN = os.getpid()
class Stop(Exception):
    pass
def handler(signum, frame):
    if os.getpid() != MAIN:
        os.write(2, b"the verb's SIGTERM handler ran in a forked child\n")
    raise Stop
signal.signal(signal.SIGTERM, handler)
end, n = time.monotonic() + float(sys.argv[1]), 0
while time.monotonic() < end:
    with Renderer():   # closed at once: SIGTERM to a renderer that has just been forked
        n += 1
print(f"done {os.getpid()} {n}", flush=True)
"""


@pytest.mark.skipif(not hasattr(os, "fork"), reason="the renderer forks")
def test_a_renderer_ended_as_it_starts_never_runs_the_verbs_handler(tmp_path):
    """SIGTERM to a renderer in the moment after fork(): its own handlers are set before it
    sees a signal (signals held around the fork). Before, the verb's SIGTERM handler ran in
    the child (raising Terminated in a copy of the verb, which could return into the verb's
    code) a few times a second of this loop."""
    proc = subprocess.run([sys.executable, "-c", _RACE, "1.5"], capture_output=True,
                          text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "forked child" not in proc.stderr and "Traceback" not in proc.stderr, proc.stderr
    lines = proc.stdout.split("\n")
    assert len([ln for ln in lines if ln.startswith("done")]) == 1, proc.stdout
    assert int(lines[0].split()[2]) > 20   # close() does not wait seconds for a new renderer
