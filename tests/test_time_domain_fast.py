"""The time-domain map at the speed of its FMU runs (issue 25).

* FMURunner.run_sampled gives run()'s numbers bit for bit (both builds, reused instance, a
  coarser and an uneven grid), reads an output only in the last seconds asked (nan before),
  leaves FMI 3.0 and Model Exchange to run(), and fails as run() fails, word for word;
* run_verdict's verdicts on the sampled path are those of run();
* engine.submit_chunks starts the workers and keeps them busy before results() is asked
  for, returns map_chunks' results, leaves a chunk's error or a dead worker to results()
  (on_error, raising) as map_chunks does, and ends every worker when its block is left
  without them;
* start_time_domain_sweep + comparison(grid) is time_domain_sweep; the stability verb starts
  its FMU runs before its eigenvalue map; a Ctrl-C during that map ends every worker.
"""
from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from discbrake7dof.physics import DEFAULT, RPM
from harness.analysis import time_domain as TD
from harness.operating_point import OperatingPoint
from harness.simulation import engine
from harness.simulation.fmu import FMURunError, FMURunner, StartValuesRefused

OUTS = ["a_y1", "stuck1", "stuck2"]


def _sv(F, rpm, **extra):
    sv = OperatingPoint(F, rpm * RPM, DEFAULT, {}).start_values(from_equilibrium=False)
    sv.update(extra)
    return sv


@pytest.fixture(params=["pythonfmu", "native"])
def build(request):
    return request.getfixturevalue("fmu_path" if request.param == "pythonfmu" else "native_fmu")


def test_run_sampled_gives_runs_numbers_bit_for_bit(build):
    """Cells of every kind (stick-slip at 15 rpm, growing, decaying), on one reused instance
    each way, alternating; also an interval that does not divide the run and one of 2 ms."""
    with FMURunner(build) as fast, FMURunner(build) as slow:
        for F, rpm, stop, dt in [(1000.0, 15.0, 0.6, 1e-3), (1000.0, 200.0, 0.6, 1e-3),
                                 (300.0, 100.0, 0.6, 1e-3), (1000.0, 15.0, 0.3, 7e-4),
                                 (600.0, 150.0, 0.5, 2e-3)]:
            a = fast.run_sampled(_sv(F, rpm), stop_time=stop, output_interval=dt, outputs=OUTS)
            b = slow.run(_sv(F, rpm), stop_time=stop, output_interval=dt, outputs=OUTS)
            assert set(a) == {"time", *OUTS}
            for name in ("time", *OUTS):
                assert a[name].dtype == float and np.array_equal(a[name], b[name]), (F, rpm, name)
        stuck = fast.run_sampled(_sv(1000.0, 15.0), stop_time=0.6, output_interval=1e-3,
                                 outputs=OUTS)
        assert stuck["stuck1"].max() == 1.0  # the flags were read: 15 rpm, 1000 N sticks


def test_run_sampled_reads_an_output_only_in_the_last_seconds_asked(native_fmu):
    with FMURunner(native_fmu) as fast, FMURunner(native_fmu) as slow:
        a = fast.run_sampled(_sv(1000.0, 15.0), stop_time=0.6, output_interval=1e-3,
                             outputs=OUTS, last={"stuck1": 0.25, "stuck2": 0.25})
        b = slow.run(_sv(1000.0, 15.0), stop_time=0.6, output_interval=1e-3, outputs=OUTS)
    late = b["time"] >= b["time"][-1] - 0.25
    assert late.sum() == 251 and np.array_equal(a["a_y1"], b["a_y1"])
    for name in ("stuck1", "stuck2"):
        assert np.isnan(a[name][~late]).all() and np.array_equal(a[name][late], b[name][late])
    with FMURunner(native_fmu) as r:  # `last` of an output not asked for: not this path
        assert r.run_sampled(_sv(1.0, 1.0), stop_time=0.1, output_interval=1e-3,
                             outputs=["a_y1"], last={"stuck1": 0.1}) is None


def test_run_sampled_leaves_model_exchange_and_fmi3_to_run(native_fmu, fmi3_fmu):
    with FMURunner(native_fmu, interface="me") as me, FMURunner(fmi3_fmu) as f3:
        for r in (me, f3):
            assert r.run_sampled(_sv(500.0, 150.0), stop_time=0.1, output_interval=1e-3,
                                 outputs=OUTS) is None


@pytest.mark.parametrize("extra, error", [
    ({"max_step": 0.0}, StartValuesRefused),                          # refused at initialization
    ({"A_piston": 1e300, "brake_pressure": 1e10}, FMURunError),         # a step fails mid-run
])
def test_run_sampled_fails_as_run_fails_word_for_word(build, extra, error):
    """And the instance runs the next cell as a fresh one would."""
    with FMURunner(build) as fast, FMURunner(build) as slow:
        with pytest.raises(error) as a:
            fast.run_sampled(_sv(500.0, 150.0, **extra), stop_time=0.05, output_interval=1e-3,
                             outputs=OUTS)
        with pytest.raises(error) as b:
            slow.run(_sv(500.0, 150.0, **extra), stop_time=0.05, output_interval=1e-3,
                     outputs=OUTS)
        assert type(a.value) is type(b.value) and str(a.value) == str(b.value)
        assert fast.messages == slow.messages
        after = fast.run_sampled(_sv(1000.0, 200.0), stop_time=0.2, output_interval=1e-3,
                                 outputs=OUTS)
        ref = slow.run(_sv(1000.0, 200.0), stop_time=0.2, output_interval=1e-3, outputs=OUTS)
        assert np.array_equal(after["a_y1"], ref["a_y1"])


class _RunOnly:
    """An FMURunner seen through run() alone (what run_verdict did before run_sampled)."""

    def __init__(self, runner):
        self.runner = runner

    def run(self, *a, **kw):
        return self.runner.run(*a, **kw)


def test_run_verdicts_on_the_sampled_path_are_runs(native_fmu):
    with FMURunner(native_fmu) as fast, FMURunner(native_fmu) as slow:
        seen = set()
        for F, rpm in [(1000.0, 15.0), (1000.0, 200.0), (300.0, 100.0), (600.0, 83.0)]:
            a, ra = TD.run_verdict(fast, F, rpm, DEFAULT)
            b, rb = TD.run_verdict(_RunOnly(slow), F, rpm, DEFAULT)
            assert a == b and np.array_equal(ra["a_y1"], rb["a_y1"])
            late = rb["time"] >= rb["time"][-1] - 0.5
            assert np.array_equal(ra["stuck1"][late], rb["stuck1"][late])
            assert np.isnan(ra["stuck1"][~late]).all()  # read only where the verdict looks
            seen.add(a.verdict)
        assert {"limit cycle", "growing", "decaying"} <= seen


# --------------------------------------------------------------------------- submit_chunks

def test_submitted_chunks_all_run_before_their_results_are_asked_for(tmp_path):
    import design_engine_chunks as chunks

    marks = tmp_path / "marks"
    marks.mkdir()
    items = [str(marks / f"{k}") for k in range(6)]
    with engine.submit_chunks(chunks.touch, items, workers=2, chunk_size=1,
                              progress=False) as pending:
        deadline = time.monotonic() + 60
        while len(os.listdir(marks)) < len(items) and time.monotonic() < deadline:
            time.sleep(0.05)
        # every chunk ran while nobody asked for results: the workers took their first
        # chunks at once and the feeder handed them the others as they finished
        assert len(os.listdir(marks)) == len(items)
        assert pending.results() == items
        with pytest.raises(RuntimeError, match="once"):
            pending.results()
    assert sorted(os.listdir(marks)) == sorted(os.path.basename(i) for i in items)


def test_what_goes_wrong_while_nobody_collects_is_dealt_with_by_results():
    """A worker that dies and a chunk that raises while the caller is busy elsewhere: results()
    hands them to on_error (the dead worker replaced, the other chunks run) or raises."""
    import design_engine_chunks as chunks

    reasons = []

    def on_error(chunk, reason):
        reasons.append(reason)
        return [reason] * len(chunk)
    items = [1, chunks.ExitOnArrival(7), 3, 4, 5]
    with engine.submit_chunks(list, items, workers=2, chunk_size=1, progress=False,
                              on_error=on_error) as pending:
        time.sleep(2.0)
        out = pending.results()
    died = "worker process died (exit code 7) while running chunk 1 of 5"
    assert out == [1, died, 3, 4, 5] and reasons == [died]
    with engine.submit_chunks(dict, [1, 2], workers=2, chunk_size=1, progress=False) as pending:
        time.sleep(1.0)
        with pytest.raises(TypeError):
            pending.results()


def test_a_submission_left_without_its_results_ends_every_worker():
    import design_engine_chunks as chunks

    with engine.submit_chunks(chunks.sleepy, [30.0, 30.0], workers=2, chunk_size=1,
                              progress=False) as pending:
        pids = [p.pid for p, _ in pending._pool.procs]
        scratch = pending._pool.scratch
        assert len(pids) == 2 and all(p.is_alive() for p, _ in pending._pool.procs)
        t0 = time.monotonic()
    assert time.monotonic() - t0 < 3.0  # terminated, not waited for
    for pid in pids:  # ended and reaped
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)
    assert not os.path.exists(scratch)


@pytest.mark.parametrize("scheduler, workers", [("serial", 2), (None, 1)])
def test_a_submission_in_this_process_runs_at_results(scheduler, workers):
    ran = []

    def func(chunk):
        ran.append(list(chunk))
        return [2 * x for x in chunk]
    with engine.submit_chunks(func, [1, 2, 3], workers=workers, chunk_size=2, progress=False,
                              scheduler=scheduler) as pending:
        assert ran == []
        assert pending.results() == [2, 4, 6] and ran == [[1, 2], [3]]


# --------------------------------------------------------------------------- the sweep

def test_a_started_sweep_compares_like_time_domain_sweep(native_fmu):
    from harness.analysis.boundary import evaluate_grid

    forces, speeds = [300.0, 1000.0], [15.0, 200.0]
    grid = evaluate_grid(forces, speeds, p=DEFAULT)
    kw = dict(p=DEFAULT, stop_time=1.0, workers=2, chunk_size=1, progress=False)
    with TD.start_time_domain_sweep(native_fmu, forces, speeds, **kw) as pending:
        with pytest.raises(ValueError, match="not the one of the sweep"):
            pending.comparison(evaluate_grid(forces, [15.0], p=DEFAULT))
        started = pending.comparison(grid)
    direct = TD.time_domain_sweep(native_fmu, grid=grid, **kw)
    assert [c.td for c in started.cells] == [c.td for c in direct.cells]
    assert [(c.rpm, c.F, c.status) for c in started.cells] == [
        (c.rpm, c.F, c.status) for c in direct.cells]


def test_the_stability_verb_starts_its_fmu_runs_before_its_eigenvalue_map(
        native_fmu, tmp_path, monkeypatch):
    from harness.analysis import boundary
    from harness.cli import main

    order = []
    real_submit, real_grid = engine.submit_chunks, boundary.evaluate_grid

    def submit(*a, **kw):
        order.append("FMU runs")
        return real_submit(*a, **kw)

    def grid(*a, **kw):
        order.append("eigenvalues")
        return real_grid(*a, **kw)
    monkeypatch.setattr(engine, "submit_chunks", submit)
    monkeypatch.setattr(boundary, "evaluate_grid", grid)
    assert main(["stability", "--time-domain", "--fmu", str(native_fmu), "--forces", "300,1000",
                 "--speeds", "15,200", "--stop-time", "1", "--no-progress",
                 "--output-dir", str(tmp_path)]) == 0
    assert order[:2] == ["FMU runs", "eigenvalues"]
    assert (tmp_path / "time_domain.csv").read_text().count("\n") == 5


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_an_interrupt_during_the_eigenvalue_map_ends_every_worker(native_fmu, tmp_path, sig):
    """A grid whose eigenvalue part lasts long: the workers run (their FMU is extracted)
    while the parent is still in its eigenvalue map; the interrupt ends them all, fast."""
    from test_interrupts import _interrupt_and_check, _start, _wait_until_running

    proc, out, tmp = _start(tmp_path, "stability", "--time-domain", "--fmu", str(native_fmu),
                            "--forces", "0:1500:60", "--speeds", "0:300:60", "--workers", "2",
                            "--no-progress")
    _wait_until_running(proc, tmp)
    assert "grid:" not in (tmp_path / "stdout").read_text()  # still in the eigenvalue map
    _interrupt_and_check(proc, out, tmp, sig, sig == signal.SIGINT, "stability")
