"""history draws its figures in a renderer process forked when the verb starts
(harness.presentation.render, issue 25): the figures come from another process, the
files are those of the serial path, a figure that fails ends the verb with exit 3 and its
reason and no result folder, and SIGTERM / Ctrl-C while the figures are drawn end every
process of the verb with no result."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from harness.analysis import history as H
from harness.cli import main
from sessions import left_alive, session_processes

ARGS = ["--force", "1000", "--rpm", "150", "--stop-time", "0.6", "--no-progress"]


def _history(fmu, out, *extra):
    return main(["history", "--fmu", str(fmu), *ARGS, "--output-dir", str(out), *extra])


def _record_pid(monkeypatch, tmp_path, name="plot_phase"):
    """Wrap a figure function so that it writes the id of the process that draws it."""
    real = getattr(H, name)
    mark = tmp_path / f"{name}.pid"

    def wrapped(*a, **k):
        mark.write_text(str(os.getpid()))
        return real(*a, **k)

    monkeypatch.setattr(H, name, wrapped)
    return mark


def test_figures_are_drawn_in_another_process_with_the_serial_files(native_fmu, tmp_path,
                                                                    monkeypatch):
    mark = _record_pid(monkeypatch, tmp_path)
    assert _history(native_fmu, tmp_path / "forked") == 0
    assert int(mark.read_text()) != os.getpid()
    monkeypatch.setenv("DISCBRAKE_SERIAL_FIGURES", "1")
    assert _history(native_fmu, tmp_path / "serial") == 0
    assert int(mark.read_text()) == os.getpid()
    a, b = tmp_path / "forked" / "F1000N_150rpm", tmp_path / "serial" / "F1000N_150rpm"
    names = sorted(p.name for p in a.iterdir())
    assert names == sorted(p.name for p in b.iterdir())
    assert {"accelerations.png", "phase.png", "spectrum.png", "result.csv"} <= set(names)
    for n in names:
        assert (a / n).read_bytes() == (b / n).read_bytes(), n


def test_a_failing_figure_is_exit_3_with_its_reason_and_no_result(native_fmu, tmp_path,
                                                                 monkeypatch, capsys):
    def broken(case, res, path):
        raise RuntimeError("no ink in the spectrum")

    monkeypatch.setattr(H, "plot_spectrum", broken)
    assert _history(native_fmu, tmp_path / "out") == 3
    err = capsys.readouterr().err
    assert "internal error" in err and "no ink in the spectrum" in err and "spectrum.png" in err
    assert not (tmp_path / "out" / "F1000N_150rpm").exists()
    assert not [p for p in (tmp_path / "out").iterdir()] if (tmp_path / "out").exists() else True


def test_the_csv_is_the_bytes_savetxt_writes(tmp_path):
    import numpy as np

    rng = np.random.default_rng(3)
    res = np.zeros(9001, dtype=[("time", float), ("a_y1", float), ("stuck1", np.int32),
                                ("y1", float)])
    res["time"] = np.arange(res.size) * 1e-4
    res["a_y1"] = rng.standard_normal(res.size) * 10.0 ** rng.integers(-300, 300, res.size)
    res["a_y1"][:3] = [np.nan, np.inf, -0.0]
    res["stuck1"] = rng.integers(0, 2, res.size)
    res["y1"] = rng.standard_normal(res.size)
    H.write_result_csv(res, tmp_path / "new.csv")
    unit = H.result_units()
    header = ",".join(f"{n}[{unit[n]}]" if unit.get(n) not in (None, "", "1") else n
                      for n in res.dtype.names)
    np.savetxt(tmp_path / "old.csv", np.column_stack([res[n] for n in res.dtype.names]),
               delimiter=",", header=header, comments="", fmt="%.17g")
    assert (tmp_path / "new.csv").read_bytes() == (tmp_path / "old.csv").read_bytes()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("sig,to_group,code", [(signal.SIGTERM, False, 143),
                                               (signal.SIGINT, True, 130)])
def test_a_signal_while_the_figures_are_drawn_ends_every_process(native_fmu, tmp_path, sig,
                                                                 to_group, code):
    out = tmp_path / "out"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    with open(tmp_path / "stderr", "wb") as se:
        # three cases of 3 s: figures of the first are drawn while the next ones run
        proc = subprocess.Popen([sys.executable, "-m", "harness", "history", "--fmu",
                                 str(native_fmu), "--no-progress", "--output-dir", str(out)],
                                stdout=subprocess.DEVNULL, stderr=se, start_new_session=True,
                                env=env)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:   # the renderer and at least one figure process
        assert proc.poll() is None, (tmp_path / "stderr").read_text()
        if len(session_processes(proc.pid)) >= 2:
            break
        time.sleep(0.02)
    else:
        raise AssertionError("no figure process within 60 s")
    (os.killpg if to_group else os.kill)(proc.pid, sig)
    try:
        proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        raise AssertionError("the verb did not end within 10 s of the signal")
    left = left_alive(proc.pid, within=5.0)
    err = (tmp_path / "stderr").read_text()
    assert proc.returncode == code, err
    assert not left, f"processes left alive after the verb ended: {left}"
    assert "Traceback" not in err
    assert not out.exists() or not [p for p in out.iterdir() if not p.name.startswith(".")], \
        sorted(os.listdir(out))
    assert not out.exists() or not list(out.glob(".*partial*")), sorted(os.listdir(out))
